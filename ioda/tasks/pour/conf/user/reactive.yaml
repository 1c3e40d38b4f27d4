# pour: watches the cup and the scales; pours while the cup is over the next bin until the
# bin has its share (68 g) or the cup has left it.
_target_: ioda.tasks.pour.users.ReactiveUser
noise: 0.05          # std of Gaussian noise on each roll-rate command (action units)
lag_steps: 4         # reaction delay (steps of 0.05 s): acts on what it saw 0.2 s ago
tip: alternate       # +1 tips the mouth toward -y, -1 toward +y; alternate = by (seed + episode) parity
anticipate_g: 10.0   # stop this much short of 68 g, for the beads still falling
flow_deg: 80.0       # roll at which it expects the first beads to leave (deg)
back_deg: 15.0       # how far it rolls back after a pour (deg)
hold_deg: 0.0        # roll before the first pour (deg)
speed: 1.0           # roll speed to and from a pour (fraction of 1.5 rad/s)
seek_speed: 0.2      # roll speed while tipping further for beads to flow
stream: 2.0          # beads per step it lets flow before tipping back
over_frac: 0.75      # how deep over a bin the cup must be to start pouring (of its half-width)
reading: bin_mass_g  # what it reads as a bin's scale: bin_mass_g (counted) or scale_g (sensor)
order: pass          # pass: bins in the order the cup passes them; any: whichever bin it is over
start_x: null        # pour only once the cup's x reached this (m); null: from the start
