# lander: Reddy et al. (2018)'s laggy pilot: the ideal pilot, but the previous command repeated w.p. lambda.
_target_: ioda.tasks.lander.users.LateralPilot
epsilon: 0.0
lag: 0.85      # probability of repeating the previous command (lambda)
gain: 1.5
damping: 1.5
