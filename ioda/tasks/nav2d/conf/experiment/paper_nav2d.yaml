# @package _global_
# The paper's simulation (Fig. 2): rl / stop / ioda (Deep SVDD + L1) on both variants at
# the levels near, mid, sparse and far (the benign-OOD level unseen_goals is on the
# leaderboard), replicated over the five shipped policies of each variant (policy
# seeds): 120 jobs.
#   ioda-bench +experiment=paper_nav2d hydra.sweep.dir=outputs/paper_nav2d
#   ioda-report outputs/paper_nav2d
defaults:
  - override /task: nav2d
  - override /detector: deep_svdd
  - override /metric: l1
  - override /search: kdtree

episodes: 30

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      condition: rl,stop,ioda
      task.level: near,mid,sparse,far
      task.variant: leave_penalty,return
      task.policy_seed: range(5)
