# @package _global_
# The detector leaderboard (docs/leaderboard.md): every registered detector, built-in and
# third-party, under IODA with the paper's L1 metric and an exact search (kd-tree), over
# levels x variants x policy seeds: 5 x 2 x 5 runs per detector, 20 episodes each (the
# size benchmarks/power.py chose: benchmarks/results/power.md).
# unseen_goals is the benign-OOD level (flagging its unfamiliar states costs), sparse the
# one where D is sparse; near, mid and far test how far the policy's behaviour carries.
#   ioda-bench +experiment=leaderboard_nav2d hydra.sweep.dir=outputs/leaderboard_nav2d
#   ioda-report outputs/leaderboard_nav2d
defaults:
  - override /task: nav2d
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree
  - override /hydra/launcher: joblib  # every core (hydra.launcher.n_jobs=1: one at a time)

episodes: 20

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: near,mid,sparse,far,unseen_goals
      task.variant: leave_penalty,return
      task.policy_seed: range(5)
