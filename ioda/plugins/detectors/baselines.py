"""Two detectors that must lose: `never` (no state is OOD) and `always` (every state is).

They bracket every real detector on a leaderboard. `never` leaves the policy on the real
state, so IODA with it is the unaltered policy (the `rl` condition); `always` hands the
policy the nearest state of D at every step, a pure nearest-neighbour projection. Both
score every state alike (0), so their AUROC against any label is 0.5: they know nothing
about which states are unfamiliar, and only their thresholds differ.

They declare `baseline`: the conformance checks that far states score above D and are
flagged do not apply to a detector that ignores the state on purpose.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import as_states


class _Constant(Detector):
    """Scores every state 0 and puts the threshold above or below that score."""

    baseline: ClassVar[bool] = True
    extend_strategy: ClassVar[str] = "exact"  # nothing depends on D
    _threshold: ClassVar[float]

    def __init__(self):  # no parameters: nothing to tune
        pass

    def fit(self, X, y=None) -> _Constant:
        """Record the state dimension and set `threshold_`; returns `self`.

        Args:
            X: the history's states, at least 2.
            y: ignored; there for scikit-learn's `fit(X, y=None)` convention.
        """
        X = as_states(X, name="history", min_rows=2)
        self.dim_ = X.shape[1]
        self.decision_scores_ = np.zeros(len(X))
        self.threshold_ = float(self._threshold)
        return self

    def _score(self, X: np.ndarray) -> np.ndarray:
        return np.zeros(len(X))


class Never(_Constant):
    """No state is out of distribution: IODA with `never` is the unaltered policy.

    Example:
        >>> import numpy as np
        >>> Never().fit(np.zeros((3, 2))).predict(np.full((1, 2), 1e9)).tolist()
        [False]
    """

    name: ClassVar[str] = "never"
    _threshold: ClassVar[float] = 1.0


class Always(_Constant):
    """Every state is out of distribution: the policy always sees the nearest state of D.

    Example:
        >>> import numpy as np
        >>> Always().fit(np.zeros((3, 2))).predict(np.zeros((1, 2))).tolist()
        [True]
    """

    name: ClassVar[str] = "always"
    _threshold: ClassVar[float] = -1.0


@hookimpl
def register_detectors():
    return [Never, Always]
