# nav2d: an optimal x-position controller steering to each subgoal, then the goal.
_target_: ioda.tasks.nav2d.users.XPositionUser
noise: 0.0       # std of Gaussian noise on the user's command
lag_steps: 0     # the user acts on the observation this many steps old
gain: 20.0       # action units per unit of x error (20 = time-optimal for the default env)
