# @package _global_
# Every registered detector x metric x search under IODA on nav2d (third-party plugins too).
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
