# @package _global_
# Detection lead time (docs/leaderboard.md, "Detection lead time"): every registered
# detector watches the unaltered policy (condition=rl monitor=true: it flags, never acts),
# so each sees the same episodes; on those that fail, how early it flags. 2 levels x 5
# policy seeds per detector, 20 episodes each.
#   ioda-bench +experiment=lead_time_nav2d hydra.sweep.dir=outputs/lead_time_nav2d
defaults:
  - override /task: nav2d
  - override /condition: rl
  - override /metric: l1
  - override /search: kdtree
  - override /hydra/launcher: joblib  # every core (hydra.launcher.n_jobs=1: one at a time)

monitor: true
episodes: 20

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: sparse,far
      task.variant: leave_penalty
      task.policy_seed: range(5)
