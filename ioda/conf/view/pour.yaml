# Pour-v0 in the window: the MuJoCo side camera; the bins' scale readings beside it.
_target_: ioda.play.views.pour.PourView
reading: scale_g      # scale_g: the force-sensor scales; bin_mass_g: beads counted per bin
full_g: 120.0         # reading at the top of a bar (g)
