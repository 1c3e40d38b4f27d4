# @package _global_
# The study's observed strategies as users, on the paper's configuration: the STOP
# participant who learned to wait (expectation_wait) and the RL participant who waited until
# the end of the bed and poured while the robot moved back (reactive_late), under every
# condition, over the three carry policies, 20 trials each. 18 jobs, 360 trials.
#   ioda-bench +experiment=pour_strategies hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=outputs/pour_strategies
defaults:
  - override /task: pour
  - override /detector: deep_svdd
  - override /metric: l1
  - override /search: kdtree

episodes: 20

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      condition: rl,stop,ioda
      user: expectation_wait,reactive_late
      task.policy_seed: 0,1,2
