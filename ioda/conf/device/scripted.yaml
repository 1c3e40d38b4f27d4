# A replayed key log (tests, demos): real key events posted into the window's queue.
# Entries: {screen: <glob over screen names>, frame: N, down: KEY} or {..., up: KEY}; the
# keys_<episode>.json that ioda-play records is such a log.
_target_: ioda.play.devices.ScriptedDevice
log: []               # a .json/.yaml file, or the entries inline
jitter: false         # real time: post each event at a random moment of its frame
seed: 0
keys: null
speed: 1.0
slow_key: left shift
slow: 0.2
