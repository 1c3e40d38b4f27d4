# @package _global_
# A CI-sized leaderboard_pour: that preset (inherited) at the two levels where the tilt pours
# (tilt90, study), the expectation user, one carry policy, 2 trials of 40 beads each.
#   ioda-bench +experiment=leaderboard_pour_ci hydra.sweep.dir=outputs/leaderboard_pour_ci
defaults:
  - leaderboard_pour
  - _self_

episodes: 2
task:
  n_beads: 40

hydra:
  sweeper:
    params:
      task.level: tilt90,study
      user: expectation
      task.policy_seed: 0
