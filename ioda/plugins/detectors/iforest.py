"""Isolation forest (scikit-learn) as an OOD detector."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.hookspecs import hookimpl


class IForest(Detector):
    """Scores a state by how easily random splits isolate it from D.

    Args:
        n_estimators: number of trees.
        max_samples: states drawn to build each tree.
        quantile: the threshold is this quantile of the scores on D.
        seed: random seed.
    """

    name: ClassVar[str] = "iforest"

    def __init__(self, n_estimators: int = 100, max_samples: int = 256, quantile: float = 0.99,
                 seed: int = 0):
        super().__init__(quantile=quantile)
        self.n_estimators = n_estimators
        self.max_samples = max_samples
        self.seed = seed

    def _fit(self, X: np.ndarray) -> None:
        from sklearn.ensemble import IsolationForest  # here: registering stays cheap

        self.forest_ = IsolationForest(
            n_estimators=self.n_estimators, max_samples=min(self.max_samples, len(X)),
            random_state=self.seed,
        ).fit(X)

    def _score(self, X: np.ndarray) -> np.ndarray:
        return -self.forest_.score_samples(X)


@hookimpl
def register_detectors():
    return [IForest]
