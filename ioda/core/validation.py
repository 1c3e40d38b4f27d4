"""Input checks shared by every component: states are finite float arrays of a known width."""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import issparse
from sklearn.exceptions import NotFittedError as _SklearnNotFittedError

_SMALL = 64  # arrays up to this size take the fast finiteness check


class IODAError(ValueError):
    """Raised for bad input to any ioda component; the message names the value and what is accepted."""


class NotFittedError(IODAError, _SklearnNotFittedError, RuntimeError):
    """Raised when a component is used before `fit`.

    It is also scikit-learn's `NotFittedError`, so code written for scikit-learn
    estimators catches it.
    """


def as_states(X, dim: int | None = None, *, name: str = "states", min_rows: int = 1) -> np.ndarray:
    """Return `X` as a C-contiguous float64 array of shape `(n, d)`.

    A single state of shape `(d,)` becomes `(1, d)`. Nothing is silently coerced.

    Raises:
        IODAError: for sparse or non-numeric input, the wrong number of axes, no
            columns, a width other than `dim`, fewer than `min_rows` rows, or NaN/inf
            entries.
    """
    if type(X) is not np.ndarray and issparse(X):
        raise IODAError(f"{name} must be a dense array: sparse input is not supported, "
                        f"got {type(X).__name__}")
    arr = np.asarray(X)
    if arr.dtype.kind not in "fiub":
        raise IODAError(f"{name} must be numeric, got dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise IODAError(f"{name} must have shape (n, d) or (d,), got shape {np.shape(X)}")
    if arr.shape[1] == 0:
        raise IODAError(f"got {name} of 0 feature(s) (shape={arr.shape}) while a minimum of 1 "
                        "is required.")
    if dim is not None and arr.shape[1] != dim:
        raise IODAError(
            f"{name} have dimension {arr.shape[1]}, expected {dim} (the dimension seen at fit)"
        )
    if arr.shape[0] < min_rows:
        raise IODAError(f"{name} must hold at least {min_rows} row(s), got {arr.shape[0]}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not _all_finite(arr):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise IODAError(
            f"{name} must be finite; row {bad[0]} column {bad[1]} is {arr[tuple(bad)]} "
            "(NaN and inf are refused)"
        )
    return arr


def _all_finite(arr: np.ndarray) -> bool:
    """`np.isfinite(arr).all()`, about 3x faster for the few values of one control step.

    A NaN or inf makes the sum non-finite (or `fsum` raise); a sum that overflows is
    checked exactly.
    """
    if arr.size <= _SMALL:
        try:
            if math.isfinite(math.fsum(arr.ravel().tolist())):
                return True
        except (OverflowError, ValueError):  # inf - inf raises; so does an overflow
            pass
    return bool(np.isfinite(arr).all())


def is_fitted(obj, attribute: str | None = None) -> bool:
    """Whether `obj` is fitted, by scikit-learn's rule unless `attribute` is named.

    With `attribute`, fitted means that attribute is set and not None. Without it:
    `obj.__sklearn_is_fitted__()` where the object defines it (a stateless plugin
    returns True there), else any attribute ending in `_` (and not in `__`), which `fit`
    sets and `__init__` must not.
    """
    if attribute is not None:
        return getattr(obj, attribute, None) is not None
    fitted = getattr(obj, "__sklearn_is_fitted__", None)
    if fitted is not None:
        return bool(fitted())
    return any(k.endswith("_") and not k.startswith("__") for k in vars(obj))


def check_fitted(obj, attribute: str | None = None) -> None:
    """Raise [`NotFittedError`][ioda.core.validation.NotFittedError] unless `obj` is fitted.

    See [`is_fitted`][ioda.core.validation.is_fitted] for what fitted means.
    """
    if not is_fitted(obj, attribute):
        missing = f" (no {attribute})" if attribute is not None else ""
        raise NotFittedError(
            f"{type(obj).__name__} is not fitted yet{missing}; call fit before using it"
        )
