# lander: Reddy et al. (2018)'s noisy pilot: the ideal pilot, but a uniform random command w.p. epsilon.
_target_: ioda.tasks.lander.users.LateralPilot
epsilon: 0.3   # probability of a uniform random command
lag: 0.0
gain: 1.5
damping: 1.5
