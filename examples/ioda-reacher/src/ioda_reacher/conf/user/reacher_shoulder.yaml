# reacher: a PD controller on the shoulder turning the fingertip toward the target's bearing.
_target_: ioda_reacher.users.ShoulderUser
gain: 1.0        # action units per radian of bearing error
damping: 0.1     # action units per rad/s of shoulder velocity
noise: 0.0       # std of Gaussian noise on the command (action units)
lag_steps: 0     # the user acts on the observation this many steps old (0.02 s each)
