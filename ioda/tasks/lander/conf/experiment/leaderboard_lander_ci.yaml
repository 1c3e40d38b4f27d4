# @package _global_
# leaderboard_lander at CI size, a smoke test: the same sweep (every detector, L1,
# kd-tree) at the far level, two policy seeds, 2 episodes of at most 200 steps per job.
# Too few episodes and seeds to rank the detectors.
#   ioda-bench +experiment=leaderboard_lander_ci hydra.sweep.dir=outputs/leaderboard_lander_ci
#   ioda-report outputs/leaderboard_lander_ci
defaults:
  - leaderboard_lander
  - _self_

episodes: 2

task:
  max_steps: 200

hydra:
  sweeper:
    params:
      task.level: far
      task.policy_seed: 0,1
