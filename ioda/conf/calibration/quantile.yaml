# The threshold is the detector's own quantile of its scores on D (detector.quantile).
name: quantile
