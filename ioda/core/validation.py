"""Input checks shared by every component: states are finite float arrays of a known width,
plugin parameters have the type and range they declare, and fitted quantities are finite,
checked before any native call.

The error types live in [ioda.core.errors][] and the overflow-safe statistics in
[ioda.core.numerics][].
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from scipy.sparse import issparse

from ioda.core.errors import IODAError, NotFittedError, owner_prefix

__all__ = [
    "SEED_MAX", "as_states", "check_bool", "check_fitted", "check_fitted_finite", "check_float",
    "check_int", "check_ints", "check_seed", "check_str", "is_fitted",
]

_SMALL = 64  # arrays up to this size take the fast finiteness check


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
    if arr.dtype.kind == "b":
        raise IODAError(f"{name} must be numbers, got booleans (dtype bool); convert them "
                        "explicitly (e.g. X.astype(float)) if 0/1 is what you mean")
    if arr.dtype.kind not in "fiu":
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
    """Raise [`NotFittedError`][ioda.core.errors.NotFittedError] unless `obj` is fitted.

    See [`is_fitted`][ioda.core.validation.is_fitted] for what fitted means.
    """
    if not is_fitted(obj, attribute):
        missing = f" (no {attribute})" if attribute is not None else ""
        raise NotFittedError(
            f"{type(obj).__name__} is not fitted yet{missing}; call fit before using it"
        )


# -- plugin parameters ------------------------------------------------------------------
#
# scikit-learn's convention: `__init__` only stores, `fit` validates. Every check refuses a
# bool where a number is asked (True is not 1), and names the owner, the parameter, the
# value and what is accepted.


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _range(low: float | None, high: float | None, low_open: bool = False,
           high_open: bool = False) -> str:
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {low}"
    if high is not None:
        return f"{'<' if high_open else '<='} {high}"
    return ""


def check_int(name: str, value: Any, *, low: int | None = None, high: int | None = None,
              owner: Any = None) -> int:
    """Return `value` as an `int` if it is an integer (not a bool) in `[low, high]`.

    Args:
        name: the parameter's name, for the message.
        value: what was given.
        low: inclusive lower bound (None: unbounded).
        high: inclusive upper bound (None: unbounded).
        owner: the plugin (or its name) the parameter belongs to, for the message.

    Raises:
        IODAError: naming the owner, the parameter, the value and the accepted range.

    Example:
        >>> check_int("k", 3, low=1)
        3
        >>> try:
        ...     check_int("k", True, low=1)
        ... except IODAError as exc:
        ...     print(exc)
        k must be an integer >= 1, got True (bool)
    """
    ok = _is_int(value) and (low is None or value >= low) and (high is None or value <= high)
    if not ok:
        raise IODAError(f"{owner_prefix(owner)}{name} must be an integer {_range(low, high)}".rstrip()
                        + f", got {value!r} ({type(value).__name__})")
    return int(value)


def check_float(name: str, value: Any, *, low: float | None = None, high: float | None = None,
                low_open: bool = False, high_open: bool = False, owner: Any = None) -> float:
    """Return `value` as a `float` if it is a finite real number (not a bool) in range.

    `low_open` / `high_open` make a bound exclusive. NaN and inf are always refused.

    Example:
        >>> check_float("quantile", 0.99, low=0, high=1, low_open=True)
        0.99
    """
    real = isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_)
    ok = real and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        accepted = _range(low, high, low_open, high_open)
        raise IODAError(f"{owner_prefix(owner)}{name} must be a finite number {accepted}".rstrip()
                        + f", got {value!r} ({type(value).__name__})")
    return float(value)


def check_bool(name: str, value: Any, *, owner: Any = None) -> bool:
    """Return `value` if it is a bool (`True`/`False`, not 0/1 or a string)."""
    if not isinstance(value, bool | np.bool_):
        raise IODAError(f"{owner_prefix(owner)}{name} must be True or False, got {value!r} "
                        f"({type(value).__name__})")
    return bool(value)


def check_str(name: str, value: Any, *, choices: Iterable[str] | None = None,
              owner: Any = None) -> str:
    """Return `value` if it is a non-empty string (one of `choices`, when given)."""
    options = None if choices is None else list(choices)
    if not isinstance(value, str) or not value or (options is not None and value not in options):
        accepted = "a non-empty string" if options is None else f"one of {options}"
        raise IODAError(f"{owner_prefix(owner)}{name} must be {accepted}, got {value!r} "
                        f"({type(value).__name__})")
    return value


def check_ints(name: str, value: Any, *, low: int | None = None, high: int | None = None,
               min_len: int = 0, distinct: bool = False, owner: Any = None) -> tuple[int, ...]:
    """Return `value` as a tuple of ints if it is a sequence of integers (not bools) in range.

    A string is not a sequence of integers here (no `"01" -> (0, 1)`), nor is a float
    (no `0.9 -> 0`).

    Example:
        >>> check_ints("axes", [0, 2], low=0, high=2)
        (0, 2)
    """
    items = None
    if not isinstance(value, str | bytes | dict) and not np.isscalar(value):
        try:
            items = list(value)
        except TypeError:
            items = None
    ok = items is not None and len(items) >= min_len and all(
        _is_int(v) and (low is None or v >= low) and (high is None or v <= high) for v in items)
    if ok and distinct:
        ok = len(set(int(v) for v in items)) == len(items)
    if not ok:
        what = f"integers {_range(low, high)}".rstrip()
        need = f"a list of {'at least ' + str(min_len) + ' ' if min_len else ''}"
        raise IODAError(f"{owner_prefix(owner)}{name} must be {need}{'distinct ' if distinct else ''}"
                        f"{what}, got {value!r}")
    return tuple(int(v) for v in items)


SEED_MAX = 2**32 - 1  # what numpy, scikit-learn and torch all accept


def check_seed(value: Any, *, owner: Any = None, name: str = "seed") -> int:
    """Return `value` if it is an integer seed in `[0, 2**32 - 1]`."""
    return check_int(name, value, low=0, high=SEED_MAX, owner=owner)


# -- fitted quantities -------------------------------------------------------------------


def check_fitted_finite(what: str, value: Any, *, owner: Any = None, cause: str = "",
                        positive: bool = False) -> None:
    """Refuse a fitted quantity (a threshold, a scale, a whitening) that is not finite.

    Args:
        what: what the value is, for the message ("the threshold", "the scale").
        value: a number or an array.
        owner: the plugin it belongs to.
        cause: the likely cause and the remedy, appended to the message.
        positive: also require every entry > 0 (a scale).
    """
    arr = np.asarray(value, dtype=np.float64)
    bad = ~np.isfinite(arr)
    if positive:
        bad |= ~(arr > 0)
    if bad.any():
        shown = arr if arr.size <= 6 else f"{int(bad.sum())} of {arr.size} entries bad, e.g. " \
            f"{arr[bad].ravel()[:3]}"
        need = "finite and > 0" if positive else "finite"
        raise IODAError(f"{owner_prefix(owner)}{what} fitted on the history is {shown}; it must be "
                        f"{need}" + (f": {cause}" if cause else ""))
