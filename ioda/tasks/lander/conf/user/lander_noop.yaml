# lander: Reddy et al. (2018)'s no-op pilot: the side engines stay off.
_target_: ioda.tasks.lander.users.NoopPilot
