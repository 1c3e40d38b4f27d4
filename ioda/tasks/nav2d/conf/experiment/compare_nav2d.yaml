# @package _global_
# Every registered detector x metric x search under IODA on nav2d (third-party plugins too),
# at the far level (subgoals 2.2-3.0 beyond the workspace, where the unaltered policies
# fail the user most), policy seed 0.
#   ioda-bench +experiment=compare_nav2d hydra/launcher=joblib
defaults:
  - override /task: nav2d
  - override /condition: ioda

episodes: 20

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      metric: glob(*)
      search: glob(*)
      task.variant: leave_penalty,return
      task.level: far
