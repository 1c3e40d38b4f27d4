# @package _global_
# The paper's user study (Figs. 4-6) in simulation: rl/stop/ioda x two simulated users,
# 20 seeds each (one trial per seed), Deep SVDD + L1 as in the paper.
#   ioda-bench +experiment=paper_pour hydra/launcher=joblib hydra.launcher.n_jobs=2
defaults:
  - override /task: pour
  - override /detector: deep_svdd
  - override /metric: l1
  - override /search: kdtree

episodes: 1

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      condition: rl,stop,ioda
      user: expectation,reactive
      seed: range(20)
