"""ioda-known-quality: detectors whose flags agree with a task's oracle label on q% of states.

A leaderboard that ranks detectors needs detectors whose quality is known, to measure
what differences it resolves (``benchmarks/power.py``). ``known<q>`` flags a state
exactly when the task's own oracle label says it is out of distribution
([ioda_known_quality.labels][]: nav2d's ``outside``, pour's ``tilted``), except on a
share ``1 - q`` of states, where it says the opposite:

- **errors of both kinds**: a state it gets wrong inside the label is missed, one
  outside it is a false alarm; each state is wrong with the same chance ``1 - q``,
  whatever its label, so the flags agree with the label on ``q`` of the states of any
  set of states (in expectation), and TPR = ``q``, FPR = ``1 - q``;
- **deterministic per state**: which states are wrong is a hash of the state and
  ``seed`` ([ioda_known_quality.flips][]), the same in every run; for one seed a
  better detector's wrong states are a subset of a worse one's;
- **independent per state** by default: consecutive control states are distinct, so
  errors do not persist along a trajectory; ``cell`` makes a whole grid cell of
  states share one draw, errors that come in regions.

The score is the flag itself (1.0 flagged, 0.0 not) against a threshold of 0.5. The
detectors learn nothing from D (pour's label reads D's largest roll), so they declare
``baseline``: the conformance checks that states far from D score above D do not apply.

Installing the package registers ``known100``, ``known95``, ``known90``, ``known80``
and ``known70`` (the number is the default ``quality`` in percent), and ``regional95`` ...
``regional70``, the same with ``cell=0.25`` (errors in regions); ioda itself never
registers them.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from ioda.core.base import Detector
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import as_states

from ioda_known_quality.flips import draws
from ioda_known_quality.labels import LABELS, resolve

__all__ = ["LABELS", "REGIONAL", "KnownQuality", "draws"]


class KnownQuality(Detector):
    """The task's oracle label, wrong on a share ``1 - quality`` of states.

    Args:
        quality: the chance a state's flag agrees with the label, in [0, 1].
        seed: which states are wrong (non-negative integer).
        label: the oracle label to reproduce (a name of
            [LABELS][ioda_known_quality.labels.LABELS]), or ``"auto"``: the one for the
            history's state dimension.
        cell: None: each state is wrong on its own draw; a positive size: the states
            of one grid cell of that size share one (errors in regions).

    Example:
        >>> import numpy as np
        >>> D = np.zeros((10, 4))                       # nav2d states, inside the workspace
        >>> Known100().fit(D).predict([[0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0]]).tolist()
        [False, True]
    """

    name: ClassVar[str] = "known"
    baseline: ClassVar[bool] = True

    def __init__(self, quality: float = 0.9, seed: int = 0, label: str = "auto",
                 cell: float | None = None):
        self.quality = quality
        self.seed = seed
        self.label = label
        self.cell = cell

    def fit(self, X, y=None) -> KnownQuality:
        """Resolve and fit the label on the history ``X``; sets ``threshold_`` (0.5).

        Args:
            X: the history's states, at least 2.
            y: ignored; there for scikit-learn's `fit(X, y=None)` convention.
        """
        X = as_states(X, name="history", min_rows=2)
        if (isinstance(self.quality, bool) or not isinstance(self.quality, int | float)
                or not 0 <= self.quality <= 1):
            raise IODAError(f"quality={self.quality!r} must be a number in [0, 1] (the "
                            "chance a state's flag agrees with the label)")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise IODAError(f"seed={self.seed!r} must be a non-negative integer")
        if self.cell is not None and not (isinstance(self.cell, int | float) and self.cell > 0):
            raise IODAError(f"cell={self.cell!r} must be a positive size or None")
        self.dim_ = X.shape[1]
        self.label_ = resolve(self.label, self.dim_).name
        self._labeller = LABELS[self.label_].fit(X)
        self.threshold_ = 0.5
        self.decision_scores_ = self._score(X)
        return self

    def _score(self, X: np.ndarray) -> np.ndarray:
        truth = np.asarray(self._labeller(X), dtype=bool)
        wrong = draws(X, int(self.seed), self.cell) < 1.0 - float(self.quality)
        return (truth ^ wrong).astype(np.float64)


REGION = 0.25
"""The cell size of the ``regional<q>`` detectors: errors over squares of 0.25 in every
state coordinate (nav2d's robot moves about 0.05 a step, so a wrong cell lasts ~5 steps)."""


def _named(percent: int, cell: float | None = None) -> type[KnownQuality]:
    """A registered subclass whose default quality is ``percent`` / 100 (and ``cell``)."""
    quality = percent / 100
    family = "known" if cell is None else "regional"

    def __init__(self, quality: float = quality, seed: int = 0, label: str = "auto",
                 cell: float | None = cell):
        KnownQuality.__init__(self, quality=quality, seed=seed, label=label, cell=cell)

    where = ("each state on its own draw" if cell is None
             else f"wrong over whole cells of {cell} (errors in regions)")
    doc = (f"The task's oracle label, agreeing on {percent}% of states by default, {where} "
           "(see [KnownQuality][ioda_known_quality.KnownQuality]).")
    name = f"{family.capitalize()}{percent}"
    cls = type(name, (KnownQuality,), {
        "name": f"{family}{percent}", "__init__": __init__, "__doc__": doc,
        "__module__": __name__, "__qualname__": name})
    return cls


QUALITIES = (100, 95, 90, 80, 70)
"""The registered detectors' default qualities, in percent."""
DETECTORS: tuple[type[KnownQuality], ...] = tuple(_named(q) for q in QUALITIES)
Known100, Known95, Known90, Known80, Known70 = DETECTORS
REGIONAL: tuple[type[KnownQuality], ...] = tuple(_named(q, REGION) for q in QUALITIES[1:])
"""``regional95`` ... ``regional70``: the same qualities with errors in regions (at quality
1 there are no errors, so ``known100`` stands for both families)."""
Regional95, Regional90, Regional80, Regional70 = REGIONAL


@hookimpl
def register_detectors():
    return [*DETECTORS, *REGIONAL]
