# @package _global_
# Detection lead time on pour (docs/leaderboard_pour.md): every registered detector watches
# the unaltered policy (condition=rl monitor=true), at the study level (where it spills), 3
# policy seeds, 4 episodes each (pour's episodes are long: about 10 s of CPU each).
#   ioda-bench +experiment=lead_time_pour hydra.sweep.dir=outputs/lead_time_pour
defaults:
  - override /task: pour
  - override /condition: rl
  - override /metric: l1
  - override /search: kdtree
  - override /hydra/launcher: joblib  # every core (hydra.launcher.n_jobs=1: one at a time)

monitor: true
episodes: 4

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: study
      user: expectation
      task.policy_seed: 0,1,2
