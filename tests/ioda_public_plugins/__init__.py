"""A third-party-style ioda plugin package written the way scikit-learn and PyOD users write.

Every class overrides only public methods (no `_fit`, `_score`, `_embed`, `_build` or
`_query`), validates its own input with ioda's public helpers, and registers through
the same hooks as an installed package's `ioda` entry point would.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

import ioda
from ioda.core.validation import as_states, check_fitted


class MeanDistance(ioda.Detector):
    """Score = L2 distance of a state to the history's mean, in units of its spread.

    Args:
        quantile: the threshold is this quantile of the scores on D.
    """

    name: ClassVar[str] = "mean_distance"

    def __init__(self, quantile: float = 0.99):
        self.quantile = quantile

    def fit(self, X, y=None):
        X = as_states(X, name="history", min_rows=2)
        self.center_ = X.mean(axis=0)
        self.spread_ = X.std(axis=0) + 1e-9
        self.threshold_ = float(np.quantile(self.score(X), self.quantile))
        return self

    def score(self, X):
        check_fitted(self, "center_")
        X = as_states(X, len(self.center_))
        return np.linalg.norm((X - self.center_) / self.spread_, axis=1)


class ScaledL1(ioda.Metric):
    """L1 distance after dividing each axis by its spread in D: an embedding metric (p = 1)."""

    name: ClassVar[str] = "scaled_l1"
    p: ClassVar[float] = 1

    def __init__(self, min_spread: float = 1e-9):
        self.min_spread = min_spread

    def fit(self, X, y=None):
        X = as_states(X, name="history")
        self.spread_ = np.maximum(X.std(axis=0), self.min_spread)
        return self

    def embed(self, X):
        check_fitted(self, "spread_")
        return as_states(X, len(self.spread_)) / self.spread_


class LinearScan(ioda.Search):
    """Exact search by comparing each query with every state through `metric.pairwise`."""

    name: ClassVar[str] = "linear_scan"
    supported_p: ClassVar[None] = None
    exact: ClassVar[bool] = True

    def __init__(self, block: int = 256):
        self.block = block

    def fit(self, states, metric):
        self.states_ = as_states(states, name="history")
        self.metric_ = metric
        return self

    def query(self, X, k=1):
        check_fitted(self, "states_")
        X = as_states(X, self.states_.shape[1])
        if not 1 <= k <= len(self.states_):
            raise ioda.IODAError(f"k must be between 1 and {len(self.states_)}, got {k}")
        d = np.concatenate([self.metric_.pairwise(X[i:i + self.block], self.states_)
                            for i in range(0, len(X), self.block)])
        idx = np.argsort(d, axis=1, kind="stable")[:, :k]
        return np.take_along_axis(d, idx, axis=1), idx


@ioda.hookimpl
def register_detectors():
    return [MeanDistance]


@ioda.hookimpl
def register_metrics():
    return [ScaledL1]


@ioda.hookimpl
def register_searches():
    return [LinearScan]
