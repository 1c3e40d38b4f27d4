# The task's own simulated user (nav2d: x_position).
name: auto
noise: 0.0       # std of Gaussian noise on the user's command
lag_steps: 0     # the user acts on the observation this many steps old
