"""Mahalanobis distance: whitening by the history's covariance, then L2."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ioda.core.base import Metric
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import IODAError, as_states


class Mahalanobis(Metric):
    """sqrt((s - s')^T S^-1 (s - s')) with S the covariance of D plus ``reg`` on the diagonal.

    Args:
        reg: ridge added to the covariance, relative to its mean variance, so that
            constant axes (a fixed goal, say) do not make S singular.
    """

    name: ClassVar[str] = "mahalanobis"
    p: ClassVar[float] = 2

    def __init__(self, reg: float = 1e-3):
        self.reg = reg

    def fit(self, X, y=None) -> Mahalanobis:
        X = as_states(X, name="history", min_rows=2)
        if self.reg < 0:
            raise IODAError(f"reg must be >= 0, got {self.reg}")
        cov = np.atleast_2d(np.cov(X, rowvar=False))
        scale = max(float(np.trace(cov)) / len(cov), 1e-12)
        cov = cov + self.reg * scale * np.eye(len(cov))
        # S^-1 = W^T W with W = L^-1 for S = L L^T, so the embedding is x -> W x.
        self.whitening_ = np.linalg.inv(np.linalg.cholesky(cov)).T
        self.dim_ = X.shape[1]
        return self

    def _embed(self, X: np.ndarray) -> np.ndarray:
        return X @ self.whitening_


@hookimpl
def register_metrics():
    return [Mahalanobis]
