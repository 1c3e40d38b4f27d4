"""ioda-zscore: a z-score out-of-distribution detector, as a third-party ioda plugin."""

from __future__ import annotations

from typing import ClassVar

import ioda
import numpy as np


class ZScore(ioda.Detector):
    """Score a state by its largest absolute z-score over the state's axes.

    Fitted on the history D, it stores each axis's mean and standard deviation; a state
    is as unfamiliar as its most unusual coordinate. Cheap and easy to read, but blind to
    states whose every coordinate is common while their combination is not.

    It fills in the base class's template, `_fit` and `_score` on validated input, and
    the base class validates, calibrates `threshold_` and provides `fit`, `score` and
    `predict`. Overriding the public `fit` (returning `self`, setting `threshold_`) and
    `score` instead, as scikit-learn and PyOD users do, works just as well.

    Args:
        min_std: floor on each axis's standard deviation, so an axis that is constant
            in D (a fixed goal, say) does not divide by zero.
        quantile: the threshold is this quantile of the scores on D.

    Example:
        >>> import numpy as np
        >>> D = np.random.default_rng(0).normal(size=(500, 2))
        >>> det = ZScore().fit(D)
        >>> det.predict(np.array([[0.0, 0.0], [0.0, 8.0]])).tolist()
        [False, True]
    """

    name: ClassVar[str] = "zscore"

    def __init__(self, min_std: float = 1e-6, quantile: float = 0.99):
        super().__init__(quantile=quantile)
        self.min_std = min_std

    def _fit(self, X: np.ndarray) -> None:
        if not self.min_std > 0:
            raise ioda.IODAError(f"min_std must be > 0, got {self.min_std}")
        self.mean_ = X.mean(axis=0)
        self.std_ = np.maximum(X.std(axis=0), self.min_std)

    def _score(self, X: np.ndarray) -> np.ndarray:
        return np.abs((X - self.mean_) / self.std_).max(axis=1)


@ioda.hookimpl
def register_detectors():
    return [ZScore]
