# @package _global_
# The lander's detector leaderboard: every registered detector, built-in and third-party,
# under IODA with the paper's L1 metric and an exact search (kd-tree), over the levels x
# the five shipped policies, 10 episodes each, the ideal lateral pilot. pad is where the
# policy is on familiar ground (flagging costs there), sparse the level where D is sparse.
#   ioda-bench +experiment=leaderboard_lander hydra.sweep.dir=outputs/leaderboard_lander
#   ioda-report outputs/leaderboard_lander
defaults:
  - override /task: lander
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree
  - override /hydra/launcher: joblib  # every core (hydra.launcher.n_jobs=1: one at a time)

episodes: 10

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: pad,near,far,sparse
      task.policy_seed: range(5)
