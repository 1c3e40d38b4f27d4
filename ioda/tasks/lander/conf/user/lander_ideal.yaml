# lander: the ideal lateral pilot, steering the side engines to the user's target.
_target_: ioda.tasks.lander.users.LateralPilot
epsilon: 0.0   # probability of a uniform random command (noisy pilot)
lag: 0.0       # probability of repeating the previous command (laggy pilot)
gain: 1.5      # tilt per unit of x error (gymnasium's heuristic: 0.5)
damping: 1.5   # tilt per unit of sideways speed (gymnasium's heuristic: 1.0)
