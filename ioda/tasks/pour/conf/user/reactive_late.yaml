# pour, the study's RL participant who waited until the cup was almost at the end of the bed
# and poured while the robot moved back: reactive, starting over the last bin, any bin order.
_target_: ioda.tasks.pour.users.ReactiveUser
noise: 0.05
lag_steps: 4
tip: alternate
anticipate_g: 10.0
flow_deg: 80.0
back_deg: 15.0
hold_deg: 0.0
speed: 1.0
seek_speed: 0.2
stream: 2.0
over_frac: 0.75
reading: bin_mass_g
order: any
start_x: 0.35
