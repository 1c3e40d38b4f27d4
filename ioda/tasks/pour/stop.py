"""The STOP condition's failure predicate in the pour task: are beads leaving the cup?"""

from __future__ import annotations

from ioda.core.controller import EpisodePredicate
from ioda.core.validation import check_int


class SpillWatch(EpisodePredicate):
    """True while beads leave the cup, and for ``hold_steps`` steps after the last one left.

    Beads leave a pouring cup in bursts, so the predicate holds from the step in which the
    count of beads in the cup fell until ``hold_steps`` steps without a fall have passed.
    It reads the bead count from the env (the observation holds no bead state) and updates
    at most once per simulated step, however often it is asked. The controller resets it
    with the env.

    Args:
        env: the pour env (wrapped or not).
        hold_steps: steps without a bead leaving after which the robot may move again.
    """

    def __init__(self, env, hold_steps: int = 2):
        self.env, self.hold_steps = env.unwrapped, check_int("hold_steps", hold_steps, low=1)
        self.reset()

    def reset(self) -> None:
        """Start watching a freshly reset env."""
        self._time = None
        self._count = int(self.env.beads_in_cup_mask().sum())
        self._quiet = self.hold_steps  # steps since beads last left the cup
        self.spilling = False

    def __call__(self, obs=None) -> bool:
        now = float(self.env.data.time)
        if now != self._time:
            self._time = now
            count = int(self.env.beads_in_cup_mask().sum())
            self._quiet = 0 if count < self._count else self._quiet + 1
            self._count = count
            self.spilling = self._quiet < self.hold_steps
        return self.spilling
