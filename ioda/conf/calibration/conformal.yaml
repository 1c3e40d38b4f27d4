# Split conformal calibration on episodes of D held out of fitting (docs: Runtime monitors).
# A fresh in-distribution score exceeds the threshold with probability at most alpha.
name: conformal
alpha: 0.05       # the false-alarm rate bounded, in (0, 1)
holdout: 0.2      # share of D's episodes held out of fitting to calibrate on
unit: step        # step: bound the share of steps flagged; episode: of episodes flagged at any step
bin_steps: null   # with unit=step, one threshold per bin of this many time steps (FAIL-Detect)
seed: 0           # seed of the draw of held-out episodes
