"""Input checks shared by every component: states are finite float arrays of a known width."""

from __future__ import annotations

import numpy as np


class IODAError(ValueError):
    """Raised for bad input to any ioda component; the message names the value and what is accepted."""


class NotFittedError(IODAError, RuntimeError):
    """Raised when a component is used before ``fit``."""


def as_states(X, dim: int | None = None, *, name: str = "states", min_rows: int = 1) -> np.ndarray:
    """Return ``X`` as a C-contiguous float64 array of shape ``(n, d)``.

    A single state of shape ``(d,)`` becomes ``(1, d)``. Raises :class:`IODAError` for
    non-numeric input, the wrong number of axes, a width other than ``dim``, fewer than
    ``min_rows`` rows, or NaN/inf entries. Nothing is silently coerced.
    """
    arr = np.asarray(X)
    if arr.dtype.kind not in "fiub":
        raise IODAError(f"{name} must be numeric, got dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise IODAError(f"{name} must have shape (n, d) or (d,), got shape {np.shape(X)}")
    if dim is not None and arr.shape[1] != dim:
        raise IODAError(
            f"{name} have dimension {arr.shape[1]}, expected {dim} (the dimension seen at fit)"
        )
    if arr.shape[0] < min_rows:
        raise IODAError(f"{name} must hold at least {min_rows} row(s), got {arr.shape[0]}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise IODAError(
            f"{name} must be finite; row {bad[0]} column {bad[1]} is {arr[tuple(bad)]}"
        )
    return arr


def check_fitted(obj, attribute: str) -> None:
    """Raise :class:`NotFittedError` unless ``obj`` has the learned ``attribute``."""
    if getattr(obj, attribute, None) is None:
        raise NotFittedError(
            f"{type(obj).__name__} is not fitted yet; call fit(X) before using it"
        )
