# The keyboard: a key pair per driven axis (the user's axes first). null keys = the arrow
# keys, then a/d, s/w, j/l, k/i. A full press is the task's full rate, as the simulated users.
_target_: ioda.play.devices.KeyboardDevice
keys: null            # [[negative, positive], ...] pygame key names per driven axis
speed: 1.0            # command of a full press (1 = the task's full rate)
slow_key: left shift  # held: the command is scaled to `slow` (fine control); null: none
slow: 0.2             # the reactive simulated pour user seeks beads at 0.2 of the full rate
