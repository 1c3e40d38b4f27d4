# pour: pours like `reactive`, but after each flower rolls the cup back upright (back_deg past
# any pour angle) instead of 15 deg short of where beads flowed. Between pours the cup passes
# through the rolls D knows, and there the unaltered policy carries as in D: a detector that
# leaves those states alone keeps the policy's own correction, while snapping every state
# (`always`) does not.
_target_: ioda.tasks.pour.users.ReactiveUser
noise: 0.05
lag_steps: 4
tip: alternate
anticipate_g: 10.0
flow_deg: 80.0
back_deg: 120.0      # how far it rolls back after a pour (deg): past any pour angle, to upright
hold_deg: 0.0
speed: 1.0
seek_speed: 0.2
stream: 2.0
over_frac: 0.75
reading: bin_mass_g
order: pass
start_x: null
