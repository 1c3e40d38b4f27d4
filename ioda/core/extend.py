"""What [`IODA.extend`][ioda.core.step.IODA.extend] is built of: a side buffer and a refit.

A growing D is served in two tiers. At once, on the calling thread, the new states go
into a [BufferedSearch][ioda.core.extend.BufferedSearch]: the old index, untouched,
plus an exact brute-force search of the new states, merged into every query, so the
step is exact over the grown D straight away and the call costs time in the new states
only. Then, off the control thread, [refitted][ioda.core.extend.refitted] fits the
detector on the grown D as [ioda.build][ioda.core.build.build] would, and the search
grows (`Search.grown`: insertion or a rebuild); the step swaps both in when ready.
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import numpy as np

from ioda.core.base import Detector, Metric, Search, Tracker, takes_check_input
from ioda.core.calibration import Calibration, split_episodes
from ioda.core.errors import IODAError
from ioda.core.validation import as_states

STRATEGIES = ("exact", "incremental", "refit")


def strategy_of(detector: Detector) -> str:
    """The detector's declared `extend_strategy`, checked to be one ioda knows."""
    strategy = getattr(detector, "extend_strategy", "refit")
    if strategy not in STRATEGIES:
        raise IODAError(f"detector {_name(detector)} declares extend_strategy={strategy!r}; "
                        f"accepted: {', '.join(STRATEGIES)}")
    return strategy


class BufferedSearch(Search):
    """A fitted search over D's first `n_base` states plus an exact buffer of the states after.

    Each query asks the base for its `k` nearest, brute-forces the buffer, and keeps the
    `k` nearest of both (ties to the lower index: the base's). Exact where the base is;
    the buffer's distances are numpy's of the metric's embedding (as `brute`'s).

    Args:
        base: the fitted search over the first `n_base` states.
        new_states: `(b, d)` the states after them, indices `n_base .. n_base + b - 1`.
        metric: the fitted metric the base serves.
        n_base: how many states the base indexes.
    """

    name: ClassVar[str] = "buffered"
    supported_p: ClassVar[None] = None
    tracks: ClassVar[bool] = True

    def __init__(self, base: Search | None = None, new_states: np.ndarray | None = None,
                 metric: Metric | None = None, n_base: int = 0):
        self.base, self.new_states, self.metric, self.n_base = base, new_states, metric, n_base
        if base is None:
            return
        self._attach(metric, n_base + len(new_states), new_states.shape[1])
        self._base_unchecked = takes_check_input(base.query)
        self.p_ = metric.p
        self.embedded_ = None if metric.p is None else np.ascontiguousarray(metric.embed(new_states))

    @property
    def exact(self) -> bool:  # type: ignore[override]
        return bool(getattr(self.base, "exact", False))

    def fit(self, states, metric: Metric) -> Search:
        raise IODAError("a buffered search is made by IODA.extend, not fitted")

    def grown(self, states, metric: Metric, n_old: int) -> Search:
        return self.base.grown(states, metric, self.n_base)

    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        kb = min(k, self.n_base)
        if self._base_unchecked:
            dist, idx = self.base.query(X, kb, check_input=False)
        else:
            dist, idx = self.base.query(X, kb)
        return self.merge(X, k, dist, idx)

    def merge(self, X: np.ndarray, k: int, dist: np.ndarray,
              idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The `k` nearest of the base's answer `(dist, idx)` and of the buffer, for validated `X`."""
        bdist = self._buffer_distances(X)
        if k == 1:  # a control step: no sort
            j = bdist.argmin(axis=1)
            bd = bdist[np.arange(len(X)), j]
            closer = bd < dist[:, 0]
            if not closer.any():
                return dist, idx
            dist, idx = dist.copy(), idx.copy()
            dist[closer, 0] = bd[closer]
            idx[closer, 0] = j[closer] + self.n_base
            return dist, idx
        kk = min(k, bdist.shape[1])
        if kk < bdist.shape[1]:
            part = np.argpartition(bdist, kk - 1, axis=1)[:, :kk]
        else:
            part = np.broadcast_to(np.arange(bdist.shape[1]), bdist.shape)
        D = np.concatenate([dist, np.take_along_axis(bdist, part, axis=1)], axis=1)
        ids = np.concatenate([idx, part + self.n_base], axis=1)
        # Stable on (distance, index): the base's columns come first and hold lower indices.
        order = np.lexsort((ids, D), axis=1)[:, :k]
        return np.take_along_axis(D, order, axis=1), np.take_along_axis(ids, order, axis=1)

    def _buffer_distances(self, X: np.ndarray) -> np.ndarray:
        if self.embedded_ is None:
            return np.asarray(self.metric_.pairwise(X, self.new_states), dtype=np.float64)
        diff = np.abs(self._embed_queries(X)[:, None, :] - self.embedded_[None, :, :])
        p = self.p_
        if p == 1:
            return diff.sum(-1)
        if p == 2:
            return np.sqrt(np.einsum("qnd,qnd->qn", diff, diff))
        return (diff**p).sum(-1) ** (1.0 / p)

    def tracker(self) -> Tracker:
        """The base's tracker (if it tracks) with the buffer merged into each answer."""
        return BufferedTracker(self)


class BufferedTracker(Tracker):
    """A [BufferedSearch][ioda.core.extend.BufferedSearch]'s queries through its base's tracker."""

    def __init__(self, search: BufferedSearch):
        self.search = search
        base = search.base
        self._inner = base.tracker() if type(base).tracks else None

    def reset(self) -> None:
        if self._inner is not None:
            self._inner.reset()

    def query(self, X: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        s = self.search
        if self._inner is None:
            return s.query(X, k, check_input=False)
        if not 1 <= k <= s.n_:
            raise IODAError(f"k must be between 1 and the history size {s.n_}, got {k}")
        dist, idx = self._inner.query(X, min(k, s.n_base))
        return s.merge(X, k, dist, idx)


def unbuffered(search: Search) -> Search:
    """The search a buffered one wraps (itself otherwise): what provenance names."""
    return search.base if isinstance(search, BufferedSearch) else search


def following(detector: Detector, search: Search, shares: bool) -> Detector:
    """The detector to serve at once over the grown D (before any refit).

    A detector that shares the step's search scores through the grown one (a shallow
    copy, so the old step's detector is untouched); any other keeps its fit.
    """
    if not shares:
        return detector
    out = copy.copy(detector)
    out.search_ = search
    out._query_unchecked = takes_check_input(search.query)
    return out


def refitted(detector: Detector, history, search: Search, *, shares: bool,
             calibration: dict[str, Any] | Calibration | None, new_states: np.ndarray,
             policy=None) -> Detector:
    """A detector for the grown `history`, by its declared strategy; `detector` is not changed.

    `refit` and `exact` detectors are fitted afresh as [ioda.build][ioda.core.build.build]
    fits them (the same calibration: conformal episodes are drawn from the grown D);
    `incremental` ones update a copy with `partial_fit(new_states)` (under conformal
    calibration they are refitted: the held-out draw changes with D).
    """
    from sklearn.base import clone

    calibration = Calibration.of(calibration)
    traits = type(detector)
    if strategy_of(detector) == "incremental" and not calibration.conformal:
        out = copy.deepcopy(detector)
        out.partial_fit(as_states(new_states, history.dim, name="new states"))
        return out
    out = clone(detector)
    fit_on, held_out = history, None
    if calibration.conformal and not traits.baseline:
        fit_on, held_out = split_episodes(history, calibration)
    if traits.fits_history or traits.needs_policy:
        out.fit_history(fit_on, policy if policy is not None else getattr(detector, "policy_", None))
    elif shares:
        out.fit_with_search(history.states, search)
    else:
        out.fit(fit_on.states)
    if held_out is not None:
        out.calibrate(held_out, calibration)
    return out


def _name(part) -> str:
    return getattr(type(part), "name", type(part).__name__)
