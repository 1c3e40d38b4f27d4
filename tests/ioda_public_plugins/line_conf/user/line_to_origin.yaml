_target_: ioda_public_plugins.line.ToOrigin
gain: 5.0
