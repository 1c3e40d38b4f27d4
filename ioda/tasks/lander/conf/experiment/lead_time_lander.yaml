# @package _global_
# Detection lead time on the lander (docs/lander.md): every registered detector watches the
# unaltered policy (condition=rl monitor=true) at the two levels off the pad, 5 policy seeds,
# 10 episodes each.
#   ioda-bench +experiment=lead_time_lander hydra.sweep.dir=outputs/lead_time_lander
defaults:
  - override /task: lander
  - override /condition: rl
  - override /metric: l1
  - override /search: kdtree
  - override /hydra/launcher: joblib  # every core (hydra.launcher.n_jobs=1: one at a time)

monitor: true
episodes: 10

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: near,far
      task.policy_seed: range(5)
