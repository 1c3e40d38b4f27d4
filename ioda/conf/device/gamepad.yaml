# A gamepad (pygame joystick): a stick axis per driven axis, with a dead zone.
_target_: ioda.play.devices.GamepadDevice
index: 0              # which joystick
axes: null            # stick axis per driven axis; null = 0, 1, ...
invert: null          # per driven axis, flip its sign (a stick's y grows downward)
dead_zone: 0.15       # stick travel that counts as zero
speed: 1.0            # command of a full stick
buttons:              # request -> button number
  pause: 7
  restart: 6
  finish: 0
