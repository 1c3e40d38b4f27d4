"""The L1 and L2 distances: a selection of state axes (all by default) with a p-norm."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from ioda.core.base import Metric
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import check_span
from ioda.core.validation import as_states, check_ints

# Below this magnitude, the square of a difference at float64's resolution of the states
# (eps * |s|) underflows to 0: distinct states would be at distance 0 under L2.
SMALLEST_L2_STATES = 1e-145


def check_squares_resolve(X: np.ndarray, *, owner=None) -> None:
    """Refuse states so small (but not 0) that squared differences between them underflow.

    Raises:
        IODAError: naming the states' largest magnitude and the remedy.
    """
    top = float(np.max(np.abs(X))) if X.size else 0.0
    if 0 < top < SMALLEST_L2_STATES:
        raise IODAError(
            f"{owner.name}: the history's states are at most {top:.3g} in magnitude, so the "
            f"squared differences of L2 between such states underflow float64 (they need "
            f"states of at least {SMALLEST_L2_STATES:g}) and distinct states would be at "
            "distance 0; rescale the states or use l1 or mahalanobis")


class _Lp(Metric):
    """Shared by L1 and L2: the embedding keeps the state axes in ``axes``.

    Leaving out the axes the user drives makes the projection find the familiar state
    that matches the robot's own situation, whatever the user did to the rest.
    """

    def __init__(self, axes: Sequence[int] | None = None):
        self.axes = axes

    def fit(self, X, y=None) -> _Lp:
        X = as_states(X, name="history")
        if self.axes is None:
            self.axes_ = None
        else:  # integers only: no 0.7 -> 0, "01" -> (0, 1) or True -> 1
            axes = check_ints("axes", self.axes, low=0, high=X.shape[1] - 1, min_len=1,
                              distinct=True, owner=self)
            self.axes_ = np.array(axes, dtype=np.intp)
        # Squares of L2 overflow from about 1e154: a threshold or nearest state computed
        # from such distances is NaN or arbitrary.
        kept = X if self.axes_ is None else X[:, self.axes_]
        check_span(kept, self.p, owner=self)
        if self.p == 2:
            check_squares_resolve(kept, owner=self)
        self.dim_ = X.shape[1]
        return self

    def _embed(self, X: np.ndarray) -> np.ndarray:
        return X if self.axes_ is None else X[:, self.axes_]


class L1(_Lp):
    """Manhattan distance, sum |s_i - s'_i| over ``axes``: the paper's choice.

    Args:
        axes: the state axes the distance compares (None: all).
    """

    name: ClassVar[str] = "l1"
    p: ClassVar[float] = 1


class L2(_Lp):
    """Euclidean distance over ``axes``.

    Args:
        axes: the state axes the distance compares (None: all).
    """

    name: ClassVar[str] = "l2"
    p: ClassVar[float] = 2


@hookimpl
def register_metrics():
    return [L1, L2]
