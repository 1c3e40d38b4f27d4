# nav2d: an optimal x-position controller steering to each subgoal, then the goal.
name: x_position
noise: 0.0
lag_steps: 0
gain: 20.0
