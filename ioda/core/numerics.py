"""Overflow-safe statistics of states, and the float64 range a distance must stay within.

States near 1e308 are finite, but their sum, their squares or the `|x - y|^p` sums of a
distance overflow. These helpers compute on exactly rescaled columns, and refuse an
embedded history whose distances would overflow.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ioda.core.errors import IODAError, owner_prefix


def column_scale(X: np.ndarray) -> np.ndarray:
    """Per column, a power of two within a factor 2 of its largest magnitude (1 for a zero column).

    Dividing by a power of two is exact in floating point, so statistics computed on
    `X / column_scale(X)` and scaled back are those of `X` (bit for bit, but for entries
    1e308 times smaller than the column's largest) wherever `X`'s own computation does
    not overflow, and finite where it would.
    """
    top = np.max(np.abs(X), axis=0) if len(X) else np.zeros(X.shape[1])
    exponent = np.frexp(top)[1] - 1  # 2**(e-1) <= top < 2**e; 2**e overflows near 1.8e308
    return np.where(top > 0, np.ldexp(1.0, exponent), 1.0)


def safe_mean(X: np.ndarray) -> np.ndarray:
    """`X.mean(axis=0)` without overflow (a sum of states near 1e308 is inf)."""
    c = column_scale(X)
    return (X / c).mean(axis=0) * c


def safe_std(X: np.ndarray) -> np.ndarray:
    """`X.std(axis=0)` without overflow: 1e300-sized states give a finite std, not inf.

    Where `X.std(axis=0)` is finite the result is the same (see
    [`column_scale`][ioda.core.numerics.column_scale]).
    """
    c = column_scale(X)
    return (X / c).std(axis=0) * c


_OVERFLOW_AT = {1: "1e308", 2: "1.3e154"}


def check_span(E: np.ndarray, p: float | None, *, owner: Any = None) -> None:
    """Refuse an embedded history whose distances overflow float64 under the `p`-norm.

    The largest distance between two states of D is at most the `p`-norm of the span of
    the embedding (max - min per axis); a search computes `|e - e'|^p` sums, so those
    must be finite for a threshold or a nearest state to mean anything.

    Raises:
        IODAError: naming the span, the norm and the remedy.
    """
    if p is None or len(E) == 0:
        return
    with np.errstate(over="ignore", invalid="ignore"):
        span = np.max(E, axis=0) - np.min(E, axis=0)
        total = float(np.sum(span**p))
    if not math.isfinite(total):
        raise IODAError(
            f"{owner_prefix(owner)}the history spans up to {float(np.max(span)):.3g} along one axis of "
            f"the metric's embedding, so distances computed as sums of |x - y|^{p:g} overflow "
            f"float64 (they are finite below about {_OVERFLOW_AT[p] if p in _OVERFLOW_AT else 'a limit'}"
            "); rescale the states (or use a whitening metric such as mahalanobis)"
        )
