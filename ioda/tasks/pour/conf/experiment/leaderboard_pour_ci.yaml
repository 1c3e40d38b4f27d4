# @package _global_
# A CI-sized leaderboard_pour: every detector at the two levels where the tilt pours (tilt90,
# study), the expectation user, one carry policy, 2 trials each, 40 beads.
#   ioda-bench +experiment=leaderboard_pour_ci hydra.sweep.dir=outputs/leaderboard_pour_ci
defaults:
  - override /task: pour
  - override /condition: ioda
  - override /metric: l1
  - override /search: kdtree

episodes: 2
task:
  n_beads: 40

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      detector: glob(*)
      task.level: tilt90,study
      task.policy_seed: 0
