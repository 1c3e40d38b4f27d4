# @package _global_
# The paper's simulation (Fig. 2): Deep SVDD + L1, rl/stop/ioda on both variants.
#   ioda-bench +experiment=paper_nav2d
defaults:
  - override /task: nav2d
  - override /detector: deep_svdd
  - override /metric: l1
  - override /search: kdtree

episodes: 100

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      condition: rl,stop,ioda
      task.variant: leave_penalty,return
      seed: 0,1
