# @package _global_
# The pour leaderboard: every registered detector, built-in and third-party, under IODA with
# the paper's L1 metric and an exact search (kd-tree), over the severity levels (the largest
# roll the user drives) x both users x the three carry policies, 4 trials each (252 jobs,
# about 80 minutes with two jobs at a time on two cores; episodes=N for more). `never` is
# the unaltered policy (rl), `always` snaps every state.
#   ioda-bench +experiment=leaderboard_pour hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=outputs/leaderboard_pour
#   ioda-report outputs/leaderboard_pour
defaults:
  - override /task: pour
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree

episodes: 4

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: tilt10,tilt25,tilt45,tilt70,tilt90,tilt110,study
      user: expectation,reactive
      task.policy_seed: 0,1,2
