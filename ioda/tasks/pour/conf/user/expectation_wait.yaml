# pour, the study's STOP participant who "figured it out": plans like `expectation`, but after
# each pour waits until the cup has come as far as it had in the watched carry before the next.
_target_: ioda.tasks.pour.users.ExpectationUser
noise: 0.05
lag_steps: 4
tip: alternate
pour_deg: 85.0
pour_step_deg: 2.0
pour_s: 0.6
hold_deg: 70.0
speed: 1.0
lead_s: 0.0
wait_for_robot: true
