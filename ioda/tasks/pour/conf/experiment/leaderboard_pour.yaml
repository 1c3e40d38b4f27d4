# @package _global_
# The pour leaderboard: every registered detector, built-in and third-party, under IODA with
# the paper's L1 metric and an exact search (kd-tree), over the severity levels (the largest
# roll the user drives; tilt110 is left out: the users roll past 110 deg only once the cup is
# empty, so it repeats study) x three users x the three carry policies, 4 trials each
# (episodes=N for more). The users: the paper's two, which hold the cup tilted between
# flowers, and expectation_upright, which sets it upright between flowers: the cup then
# passes through states the unaltered policy handles, where flagging every state (`always`)
# costs. `never` is the unaltered policy (rl).
#   ioda-bench +experiment=leaderboard_pour hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweep.dir=outputs/leaderboard_pour
#   ioda-report outputs/leaderboard_pour
# A part of the grid: override its keys, e.g. user=expectation_upright task.level=tilt90,study
defaults:
  - override /task: pour
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree
  - override /hydra/launcher: joblib  # every core (hydra.launcher.n_jobs=1: one at a time)

episodes: 4

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: tilt10,tilt25,tilt45,tilt70,tilt90,study
      user: expectation,reactive,expectation_upright
      task.policy_seed: 0,1,2
