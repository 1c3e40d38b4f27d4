"""Mahalanobis distance: whitening by the history's covariance, then L2."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ioda.core.base import Metric
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import column_scale
from ioda.core.validation import as_states, check_fitted_finite, check_float

# The smallest spread of D, relative to its largest state, that the ridge scales with: a
# constant column's np.cov is rounding noise of a few float64 steps (eps = 2.2e-16) of it.
SPREAD_FLOOR = 1e-12


class Mahalanobis(Metric):
    """sqrt((s - s')^T S^-1 (s - s')) with S the covariance of D plus a ridge on the diagonal.

    The ridge is ``reg`` times D's mean variance, so the distances do not change when the
    states are scaled. Where D is constant, or its mean variance is below
    ``(1e-12 * max|s|)**2`` (a spread of about 4500 float64 steps of its states, where the
    covariance is mostly rounding), that floor replaces it: the ridge stays relative to
    the states and S invertible. A history of zeros has a floor of 1.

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
        # Everything is computed on X / c for one power of two c, an exact scaling: for
        # ordinary states this is bit for bit the covariance of X, for states of 1e154
        # and more (whose squares overflow) it is still finite, and for states near
        # 1e-308 the whitening (about 1 / c) does not overflow.
        c = float(column_scale(X).max())
        unit = X / c
        cov = np.atleast_2d(np.cov(unit, rowvar=False))
        constant = np.ptp(unit, axis=0) == 0  # exactly 0, not np.cov's rounding of the mean
        cov[constant, :] = cov[:, constant] = 0.0
        top = float(np.abs(unit).max())  # in [1, 2), or 0 for a history of zeros
        floor = (SPREAD_FLOOR * top) ** 2 if top > 0 else 1.0
        scale = max(float(np.trace(cov)) / len(cov), floor)
        cov = cov + self.reg * scale * np.eye(len(cov))
        # S^-1 = W^T W with W = L^-1 for S = L L^T, so the embedding is x -> W x.
        try:
            whitening = np.linalg.inv(np.linalg.cholesky(cov)).T
        except np.linalg.LinAlgError as exc:
            raise IODAError(f"mahalanobis: the covariance of the history is singular ({exc}); "
                            "use reg > 0") from exc
        check_fitted_finite("the whitening", whitening, owner=self,
                            cause="the covariance is singular; use reg > 0")
        if not (np.diagonal(whitening) > 0).all():  # triangular: full rank iff all > 0
            raise IODAError(f"mahalanobis: the whitening fitted on the history is singular "
                            f"(diagonal {np.diagonal(whitening).tolist()}): every distance along "
                            "some direction would be 0; rescale the states or use reg > 0")
        self.scale_ = c
        self.unit_whitening_ = whitening
        self.dim_ = X.shape[1]
        return self

    @property
    def whitening_(self) -> np.ndarray:
        """W with S^-1 = W W^T in the states' units (inf where that overflows, near 1e-308)."""
        with np.errstate(over="ignore"):
            return self.unit_whitening_ / self.scale_

    def _embed(self, X: np.ndarray) -> np.ndarray:
        return (X / self.scale_) @ self.unit_whitening_


@hookimpl
def register_metrics():
    return [Mahalanobis]
