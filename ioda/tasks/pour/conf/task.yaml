# The paper's user study (flower watering): carry a cup of beads over five bins on scales
# while the user rolls the wrist to pour. A trial ends at the goal or after 60 s (1200 steps).
n_beads: 200              # beads in the cup (2 g each: 200 = 400 g, enough for 5 x 68 g)
max_steps: 1200           # 60 s of simulated time at 0.05 s per step
bin_x: null               # bin centres along x (m); null = the study's five bins
settle_s: 0.5             # s the beads get to land after the trial, robot still, before weighing
stop_hold_steps: 2        # stop: the robot moves again this many steps after the last bead left
policy: null              # SAC zip; null = the shipped carry policy
history: null             # History .npz; null = the shipped carries (bed carry + 202 more)
history_rollouts: null    # use only the first N carries of the history (null = all)
