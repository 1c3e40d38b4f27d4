# @package _global_
# The paper's comparison on partitioned LunarLander: rl / stop / ioda (Deep SVDD + L1,
# kd-tree) at every level (pad, near, far, sparse), replicated over the five shipped
# policies (policy seeds): 60 jobs, the ideal lateral pilot.
#   ioda-bench +experiment=paper_lander hydra.sweep.dir=outputs/paper_lander
#   ioda-report outputs/paper_lander
defaults:
  - override /task: lander
  - override /detector: deep_svdd
  - override /metric: l1
  - override /search: kdtree
  - override /hydra/launcher: joblib  # every core (hydra.launcher.n_jobs=1: one at a time)

episodes: 20

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      condition: rl,stop,ioda
      task.level: pad,near,far,sparse
      task.policy_seed: range(5)
