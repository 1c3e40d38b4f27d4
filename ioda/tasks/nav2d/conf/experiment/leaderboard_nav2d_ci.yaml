# @package _global_
# leaderboard_nav2d at CI size, a smoke test: the same sweep (every detector, both
# variants, L1, kd-tree) on the three levels where flagging matters most (far: the policy
# fails outside; sparse and unseen_goals: over-flagging costs), two policy seeds, 3
# episodes per job. Too few episodes and seeds to rank the detectors.
#   ioda-bench +experiment=leaderboard_nav2d_ci hydra.sweep.dir=outputs/leaderboard_ci
#   ioda-report outputs/leaderboard_ci
defaults:
  - leaderboard_nav2d
  - _self_

episodes: 3

hydra:
  sweeper:
    params:
      task.level: far,sparse,unseen_goals
      task.policy_seed: 0,1
