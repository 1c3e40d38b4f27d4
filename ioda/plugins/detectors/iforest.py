"""Isolation forest (scikit-learn) as an OOD detector.

A blind spot, inherent to isolation by random axis-aligned splits: a state far out along
one axis only ([1e6, 0, 0] next to N(0, 1) data) is isolated only by the splits on that
axis, so its path is barely shorter than a familiar state's and it is not flagged; on a
constant history every state scores alike and nothing is ever flagged. Prefer `knn` or
`deep_svdd` where such states matter (see the docs' "Safety and reliability" page).
"""

from __future__ import annotations

import functools
from typing import ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import check_int, check_seed

# Splits lie within D's range, scaled to [-1, 1]: clipping queries far beyond it changes no
# path, and keeps them inside the float32 the trees compare in.
_CLIP = 1e6


class IForest(Detector):
    """Scores a state by how easily random splits isolate it from D.

    The states are centred and scaled per axis to [-1, 1] first (isolation forests are
    invariant to that): scikit-learn's trees compare in float32, which cannot tell
    1e8 + 1 from 1e8 nor hold 1e39.

    It misses states far out along a single axis, and flags nothing on a constant
    history (see the module docstring).

    Args:
        n_estimators: number of trees.
        max_samples: states drawn to build each tree.
        quantile: the threshold is this quantile of the scores on D.
        seed: random seed.
    """

    name: ClassVar[str] = "iforest"
    extend_strategy: ClassVar[str] = "refit"  # scikit-learn's forest has no incremental fit

    def __init__(self, n_estimators: int = 100, max_samples: int = 256, quantile: float = 0.99,
                 seed: int = 0):
        super().__init__(quantile=quantile)
        self.n_estimators = n_estimators
        self.max_samples = max_samples
        self.seed = seed

    def _fit(self, X: np.ndarray) -> None:
        check_int("n_estimators", self.n_estimators, low=1, owner=self)
        check_int("max_samples", self.max_samples, low=1, owner=self)
        check_seed(self.seed, owner=self)
        low, high = X.min(axis=0), X.max(axis=0)
        self.center_ = low / 2 + high / 2  # (low + high) / 2 overflows near 1e308
        half = high / 2 - low / 2
        self.scale_ = np.where(half > 0, half, 1.0)
        from sklearn.ensemble import IsolationForest  # here: registering stays cheap

        self.forest_ = IsolationForest(
            n_estimators=self.n_estimators, max_samples=min(self.max_samples, len(X)),
            random_state=self.seed,
        ).fit(self._scaled(X))
        self.trees_ = _kernels().flatten_forest(self.forest_)

    def _scaled(self, X: np.ndarray) -> np.ndarray:
        Z = X - self.center_
        Z /= self.scale_
        return np.clip(Z, -_CLIP, _CLIP, out=Z)

    def _score(self, X: np.ndarray) -> np.ndarray:
        # The fitted trees walked by a compiled loop: scikit-learn's own score_samples
        # (equal to 1e-12, see the tests) costs milliseconds a call in joblib and checks.
        return _kernels().forest_scores(X, self.center_, self.scale_, _CLIP, *self.trees_)


@functools.cache
def _kernels():
    """The compiled kernels, imported on first use: registering the plugin loads no numba."""
    from ioda.plugins.detectors import kernels

    return kernels


@hookimpl
def register_detectors():
    return [IForest]
