# The paper's user study (flower watering): carry a cup of beads over five bins on scales
# while the user rolls the wrist to pour. A trial ends at the goal or after 60 s (1200 steps).
n_beads: 200              # beads in the cup (2 g each: 200 = 400 g, enough for 5 x 68 g)
max_steps: 1200           # 60 s of simulated time at 0.05 s per step
bin_x: null               # bin centres along x (m); null = the study's five bins
settle_s: 0.5             # s the beads get to land after the trial, robot still, before weighing
stop_hold_steps: 2        # stop: the robot moves again this many steps after the last bead left
level: study              # severity, the largest roll the user drives: study (as it needs), tilt10, tilt25, tilt45, tilt70, tilt90, tilt110
policy_seed: 0            # the shipped carry policy (training seed 0, 1 or 2) and its history D
policy: null              # SAC zip; null = the shipped policy of policy_seed
history: null             # History .npz; null = the shipped history of policy_seed
# D holds the study's two notions apart: the carries the user watched (episodes 0-2: the bed
# carry and two other locations, "watched_episodes" in the file) and the optimal rollouts the
# OOD detector and IODA's projection are fitted on (all of D: those 3 and 100 random carries).
history_rollouts: null    # fit on only the first N carries of D (the watched ones come first; null = all)
expectation: watched      # W(s) from the carries the user watched (watched) or from all of D (all)
oracle_tol: 0.25          # behavioural oracle: the tilt changes a robot command by more than this
carry: policy             # the robot's axes: policy (the carry policy, per condition) or watched (replay the watched bed carry, the carry the user expects)
