"""Mahalanobis distance: whitening by the history's covariance, then L2."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ioda.core.base import Metric
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import column_scale
from ioda.core.validation import as_states, check_fitted_finite, check_float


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
        check_float("reg", self.reg, low=0, owner=self)
        # The covariance of X / c for one power of two c: exact scaling, so for ordinary
        # states this is bit for bit the covariance of X, and for states of 1e154 and more
        # (whose squares overflow) it is still finite.
        c = float(column_scale(X).max())
        cov = np.atleast_2d(np.cov(X / c, rowvar=False))
        # At least 1e-12 in X's units (1e-12 / c**2 here), kept within float range.
        scale = min(max(float(np.trace(cov)) / len(cov), 1e-12 / c / c, 1e-300), 1e300)
        cov = cov + self.reg * scale * np.eye(len(cov))
        # S^-1 = W^T W with W = L^-1 for S = L L^T, so the embedding is x -> W x.
        try:
            whitening = np.linalg.inv(np.linalg.cholesky(cov)).T / c
        except np.linalg.LinAlgError as exc:
            raise IODAError(f"mahalanobis: the covariance of the history is singular ({exc}); "
                            "use reg > 0") from exc
        check_fitted_finite("the whitening", whitening, owner=self,
                            cause="the covariance is singular or the states too large; use reg > 0")
        if not (np.diagonal(whitening) > 0).all():  # triangular: full rank iff all > 0
            raise IODAError(f"mahalanobis: the whitening fitted on the history is singular "
                            f"(diagonal {np.diagonal(whitening).tolist()}): every distance along "
                            "some direction would be 0; rescale the states or use reg > 0")
        self.whitening_ = whitening
        self.dim_ = X.shape[1]
        return self

    def _embed(self, X: np.ndarray) -> np.ndarray:
        return X @ self.whitening_


@hookimpl
def register_metrics():
    return [Mahalanobis]
