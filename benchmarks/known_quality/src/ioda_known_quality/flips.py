"""Which states a known-quality detector gets wrong: a hash of each state and a seed.

A state's draw ``u`` in [0, 1) is a SplitMix64 hash of the bits of its entries (or,
with ``cell``, of the grid cell it falls in) and the seed: the same state always draws
the same ``u``, in any batch, any run, any process. The detector of quality ``q``
gets a state wrong exactly when ``u < 1 - q``, so for one seed the states a better
detector gets wrong are a subset of those a worse one does.
"""

from __future__ import annotations

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(z: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser, elementwise on uint64 (wrapping arithmetic)."""
    z = z + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def draws(states: np.ndarray, seed: int, cell: float | None = None) -> np.ndarray:
    """Per state ``(n, d)`` float64: a uniform draw in [0, 1) fixed by the state and ``seed``.

    Args:
        states: the states.
        seed: a non-negative integer; another seed draws independently.
        cell: None hashes each state's exact value; a positive size hashes the grid
            cell of that size the state lies in, so the states of one cell share a draw
            (errors that come in regions, as a real detector's do).

    Example:
        >>> import numpy as np
        >>> x = np.array([[0.1, 0.2], [0.3, 0.4]])
        >>> bool((draws(x, 0) == draws(x[::-1], 0)[::-1]).all())
        True
    """
    X = np.ascontiguousarray(states, dtype=np.float64) + 0.0  # -0.0 and 0.0 draw alike
    keys = (np.floor(X / cell).astype(np.int64).view(np.uint64) if cell is not None
            else X.view(np.uint64))
    with np.errstate(over="ignore"):
        h = np.full(len(X), _mix(np.array([seed], dtype=np.uint64))[0], dtype=np.uint64)
        for j in range(X.shape[1]):
            h = _mix(h ^ keys[:, j])
    return (h >> np.uint64(11)).astype(np.float64) / 2.0**53
