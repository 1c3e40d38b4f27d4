# @package _global_
# The three conditions on the reacher with a noisy, lagging user, over two seeds.
#   ioda-bench +experiment=compare_reacher
#   ioda-report multirun/<date>
defaults:
  - override /task: reacher

episodes: 50
user:
  noise: 0.1       # the default user is noise-free and immediate: every condition reaches
  lag_steps: 2

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      condition: rl,stop,ioda
      seed: 0,1
