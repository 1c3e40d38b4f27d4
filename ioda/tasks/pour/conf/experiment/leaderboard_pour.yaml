# @package _global_
# The pour leaderboard: every registered detector, built-in and third-party, under IODA with
# the paper's L1 metric and an exact search (kd-tree), over the severity levels (the largest
# roll the user drives) x both users x the three carry policies, 10 trials each.
# condition=rl on the same grid (one job per setting, detector unused) is the baseline.
#   ioda-bench +experiment=leaderboard_pour hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=outputs/leaderboard_pour
#   ioda-report outputs/leaderboard_pour
defaults:
  - override /task: pour
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree

episodes: 10

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: tilt45,tilt70,tilt90,tilt110,study
      user: expectation,reactive
      task.policy_seed: 0,1,2
