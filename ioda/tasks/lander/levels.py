"""Named severity levels of the lander task: how far the user's target lies from what D covers.

D holds landings on the pad, the training pilot aiming at ``|x| <= 0.1`` (the pad spans
``|x| <= 0.2``). A level fixes where the user's target is drawn (``|target|`` uniform in
``target``, on a side drawn at random) and how many watched rollouts D keeps:

- ``pad``: targets on the pad's middle, as in training (the policy is on familiar ground);
- ``near``: just off the pad, 0.25-0.4 from its centre;
- ``far``: far off it, 0.5-0.7 (the world's edge is at 1);
- ``sparse``: ``near``'s targets, but the user watched only 5 rollouts: D is sparse, and
  snapping a state to it changes more than where the lander is.

``task.target_range`` and ``task.history_rollouts`` override the level's values when set.
"""

from __future__ import annotations

from dataclasses import dataclass

from ioda.core.errors import IODAError


@dataclass(frozen=True)
class Level:
    """One severity level.

    Attributes:
        name: the level's name (``task.level=<name>``).
        target: range of the target's distance from the pad's centre (observation x).
        history_rollouts: watched rollouts in D (None: all shipped).
        description: one line for the docs and the report.
    """

    name: str
    target: tuple[float, float]
    history_rollouts: int | None
    description: str


LEVELS: dict[str, Level] = {level.name: level for level in (
    Level("pad", (0.0, 0.1), None, "targets on the pad's middle, as in training"),
    Level("near", (0.25, 0.4), None, "targets just off the pad, 0.25-0.4 from its centre"),
    Level("far", (0.5, 0.7), None, "targets far off the pad, 0.5-0.7 from its centre"),
    Level("sparse", (0.25, 0.4), 5, "near's targets, but the user watched only 5 rollouts"),
)}


def get_level(name: str) -> Level:
    """The level called ``name``; an unknown name lists the levels."""
    if name not in LEVELS:
        raise IODAError(f"unknown lander level {name!r}; available: {', '.join(LEVELS)}")
    return LEVELS[name]
