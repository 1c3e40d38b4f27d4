# @package _global_
# The detector leaderboard (docs/leaderboard.md): every registered detector, built-in and
# third-party, under IODA with the paper's L1 metric and an exact search (kd-tree), over
# levels x variants x policy seeds: 4 x 2 x 5 settings per detector, 20 episodes each
# (six built-in detectors: 240 jobs, 1139 s on one core of a 2-core CPU machine).
#   ioda-bench +experiment=leaderboard_nav2d hydra.sweep.dir=outputs/leaderboard_nav2d
#   ioda-report outputs/leaderboard_nav2d
defaults:
  - override /task: nav2d
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree

episodes: 20

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: near,mid,sparse,far
      task.variant: leave_penalty,return
      task.policy_seed: range(5)
