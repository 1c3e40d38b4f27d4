# pour: plans its pours from the bed carry it watched in D, executes them open-loop in time.
_target_: ioda.tasks.pour.users.ExpectationUser
noise: 0.05          # std of Gaussian noise on each roll-rate command (action units)
lag_steps: 4         # reaction delay (steps of 0.05 s): acts on what it saw 0.2 s ago
tip: alternate       # +1 tips the mouth toward -y, -1 toward +y; alternate = by (seed + episode) parity
pour_deg: 85.0       # roll of the first pour (deg); beads start to leave a full cup near 84 deg
pour_step_deg: 2.0   # each later pour tips this much further (the cup empties)
pour_s: 0.6          # time at the pour angle per flower (s): its idea of what pours 68 g
hold_deg: 70.0       # roll between pours (deg): tilted, just short of where beads flow
speed: 1.0           # roll speed to and from a pour (fraction of 1.5 rad/s)
lead_s: 0.0          # centre each pour this much before the cup crossed the bin in D (s)
wait_for_robot: false  # true: the STOP participant who learned to wait (see expectation_wait)
