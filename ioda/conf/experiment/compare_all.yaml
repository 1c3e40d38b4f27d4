# @package _global_
# Every registered detector x metric x search under IODA on both tasks (nav2d in its
# default variant, pour with the expectation user): one job per combination of the
# installed plugins, meant for a cluster.
#   ioda-bench +experiment=compare_all hydra/launcher=slurm
defaults:
  - override /condition: ioda

episodes: 5

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      task: nav2d,pour
      detector: glob(*)
      metric: glob(*)
      search: glob(*)
