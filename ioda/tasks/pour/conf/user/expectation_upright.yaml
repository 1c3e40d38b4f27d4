# pour: plans like `expectation`, but sets the cup upright between flowers (hold_deg 0) instead
# of holding it just short of where beads flow. Between pours the cup passes through the
# rolls D knows, and there the unaltered policy carries as in D: a detector that leaves those
# states alone keeps the policy's own correction, while snapping every state (`always`) does not.
_target_: ioda.tasks.pour.users.ExpectationUser
noise: 0.05
lag_steps: 4
tip: alternate
pour_deg: 85.0
pour_step_deg: 2.0
pour_s: 0.6
hold_deg: 0.0        # roll between pours (deg): upright
speed: 1.0
lead_s: 0.0
wait_for_robot: false
