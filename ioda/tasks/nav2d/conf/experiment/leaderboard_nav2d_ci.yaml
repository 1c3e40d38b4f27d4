# @package _global_
# A CI-sized leaderboard_nav2d (minutes): every detector on the two levels that separate
# them (far, sparse), both variants, two policy seeds, 3 episodes each (48 jobs, 167 s
# on one core). A smoke test: too few episodes and seeds to rank the detectors.
#   ioda-bench +experiment=leaderboard_nav2d_ci hydra.sweep.dir=outputs/leaderboard_ci
#   ioda-report outputs/leaderboard_ci
defaults:
  - override /task: nav2d
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree

episodes: 3

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: far,sparse
      task.variant: leave_penalty,return
      task.policy_seed: 0,1
