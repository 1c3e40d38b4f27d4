"""The IODA step: Algorithm 1 of the paper, lines 2-4.

    if s is OOD:
        s <- argmin_{s' in D} d(s, s')

Everything around it (the policy, the user, the environment) lives in
[`ioda.core.controller`][ioda.core.controller].
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ioda.core.base import Detector, Metric, Search, takes_check_input
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.validation import as_states, check_int, is_fitted


def check_history(history) -> History:
    """Return `history` if it can serve a step: a [`History`][ioda.core.history.History] of 2+ states."""
    if not isinstance(history, History):
        raise IODAError(f"history must be an ioda.History, got {type(history).__name__}")
    if len(history) < 2:
        raise IODAError(f"the history must hold at least 2 states, got {len(history)}")
    return history


class IODA:
    """Replace out-of-distribution states by the nearest familiar state of the history.

    The parts come fitted, on `history.states`; [`ioda.build`][ioda.core.build.build]
    fits them from plugin names. The step calls only the parts' public methods:
    `detector.score` and `detector.threshold_`, `search.query`, and, for a detector
    that shares the search, `detector.score_from_distances` and `detector.k`.

    Args:
        detector: a fitted [`Detector`][ioda.core.base.Detector] (it has `threshold_`).
        search: a [`Search`][ioda.core.base.Search] fitted on `history.states`.
        history: the states D the user has seen.
        metric: the fitted [`Metric`][ioda.core.base.Metric] the search was fitted with;
            only recorded (in `provenance`) and exposed as `step.metric`.
        detector_shares_search: the detector was fitted through `search`
            (`fit_with_search`), so one query gives both the score and the projection.
            Only for a detector that declares `shares_search`.
        search_fallback: `"<asked>-><used>"` when the search asked for could not serve
            the metric and another one was fitted instead; None otherwise.
        cache_hits: the kinds (`"detector"`, `"metric"`, `"search"`) that were loaded
            from an artefact cache instead of fitted.
        track: for a search that declares `tracks`, keep its
            [`Tracker`][ioda.core.base.Tracker] between calls: single states given step
            after step, as a control loop gives them, are then projected faster, with
            the same answers. Call [`reset`][ioda.core.step.IODA.reset] when an episode
            starts. False opts out.
        calibration: how the detector's threshold was calibrated (the fields of a
            [Calibration][ioda.core.calibration.Calibration]); only recorded.

    A `stateful` detector (a window over time) scores the states given to `imagine` as
    its episode's next states, and a detector with `time_thresholds_` is judged against
    the threshold of the step's time since [`reset`][ioda.core.step.IODA.reset]: call it
    when an episode starts (the [Controller][ioda.Controller] does).

    Raises:
        IODAError: naming the part, when a part is not fitted, cannot handle states of
            the history's dimension, or the search returns indices outside D.

    Example:
        >>> import ioda, numpy as np
        >>> D = ioda.History(np.random.default_rng(0).normal(size=(500, 2)))
        >>> step = ioda.build(D, detector="knn", metric="l1", search="brute")
        >>> states, ood, info = step.imagine(np.array([9.0, 9.0]))
        >>> bool(ood[0]), states.shape
        (True, (1, 2))
        >>> step.provenance["detector_shares_search"]
        True
    """

    def __init__(self, detector: Detector, search: Search, history: History, *,
                 metric: Metric | None = None, detector_shares_search: bool = False,
                 search_fallback: str | None = None, cache_hits: Sequence[str] = (),
                 track: bool = True, calibration: dict[str, Any] | None = None):
        self.history = check_history(history)
        probe = history.states[-1:]
        for role, part, attribute in (("detector", detector, "threshold_"),
                                      ("search", search, None), ("metric", metric, None)):
            if part is not None and not is_fitted(part, attribute):
                missing = f" (it has no {attribute})" if attribute else ""
                raise IODAError(f"the {role} {_label(part)} is not fitted{missing}; IODA takes "
                                "fitted parts (ioda.build fits them)")
        if detector_shares_search:
            if not type(detector).shares_search:
                raise IODAError(f"detector {_label(detector)} does not declare shares_search, "
                                "so it cannot score through the projection's search")
            check_int(f"k (neighbours among the history's {len(history)} states)", detector.k,
                      low=1, high=len(history), owner=detector)
        score = _probe("detector", detector, lambda: detector.score(probe), history.dim)
        if np.shape(score) != (1,):
            raise IODAError(f"the detector {_label(detector)} scored one state as shape "
                            f"{np.shape(score)}, expected (1,)")
        _, index = _probe("search", search, lambda: search.query(probe, 1), history.dim)
        if np.shape(index) != (1, 1) or not 0 <= index[0, 0] < len(history):
            raise IODAError(f"the search {_label(search)} does not index this history of "
                            f"{len(history)} states (query gave indices {np.asarray(index).tolist()})")
        self.detector = detector
        self.search = search
        self.metric = metric
        self.detector_shares_search = bool(detector_shares_search)
        self.search_fallback = search_fallback
        self.cache_hits = list(cache_hits)
        self.calibration = dict(calibration or {"method": "quantile"})
        self._stateful = bool(type(detector).stateful)
        self._time_thresholds = detector.time_thresholds_
        self._t = 0  # steps since reset, for time-varying thresholds
        # A state is validated once per step; the parts skip it where they can.
        self._score_unchecked = takes_check_input(detector.score)
        self._query_unchecked = takes_check_input(search.query)
        self._k = int(detector.k) if self.detector_shares_search else 1
        self._tracker = search.tracker() if track and type(search).tracks else None

    @property
    def tracking(self) -> bool:
        """Whether single states are projected through the search's tracker."""
        return self._tracker is not None

    def reset(self) -> None:
        """Start an episode: forget the states of the last one (the tracker's, a stateful
        detector's) and restart the time of time-varying thresholds."""
        if self._tracker is not None:
            self._tracker.reset()
        if self._stateful:
            self.detector.reset()
        self._t = 0

    @property
    def dim(self) -> int:
        """The state dimension."""
        return self.history.dim

    @property
    def provenance(self) -> dict[str, Any]:
        """What really runs in this step, for a results table.

        Keys:
            detector: the detector's plugin name.
            metric: the metric's plugin name (None when none was given).
            search: the name of the search that runs (after any fallback).
            search_fallback: `"<asked>-><used>"` when [`ioda.build`][ioda.core.build.build]
                swapped the search for one that can serve the metric; None otherwise.
            detector_shares_search: True when the detector scores through the
                projection's search (then the detector's own `metric`/`search`
                parameters, if it has any, did not run).
            cache_hits: the kinds loaded from the artefact cache, e.g.
                `["detector", "search"]`.
            calibration: how the threshold was calibrated (`method`, and for conformal
                calibration `alpha`, `holdout`, `unit`, `bin_steps`, `seed`).
        """
        return {
            "detector": _label(self.detector),
            "metric": None if self.metric is None else _label(self.metric),
            "search": _label(self.search),
            "search_fallback": self.search_fallback,
            "detector_shares_search": self.detector_shares_search,
            "cache_hits": list(self.cache_hits),
            "calibration": dict(self.calibration),
        }

    def imagine(self, states) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
        """The states the policy should see, and which real states were out of distribution.

        Args:
            states: `(n, d)` real states, or one `(d,)` state.

        Returns:
            `(states_for_policy, is_ood, info)`: `(n, d)` states where OOD rows are
            replaced by their nearest state of D; `(n,)` bool; and `info` with
            `score` `(n,)`, `distance` `(n,)` and `index` `(n,)` of the imagined
            state (NaN and -1 for in-distribution rows).
        """
        X = as_states(states, self.dim)
        # Line 2 of Algorithm 1: is s out of distribution?
        if self.detector_shares_search:  # knn: one query gives the score and the projection
            dist, idx = self._query(X, self._k)
            score = self.detector.score_from_distances(dist)
        elif self._stateful:  # the rows are the episode's next states
            score = self.detector.score_next(X)
        elif self._score_unchecked:
            score = self.detector.score(X, check_input=False)
        else:
            score = self.detector.score(X)
        if self._time_thresholds is None:
            threshold = self.detector.threshold_
        else:
            bins = (self._t + np.arange(len(X))) // self.detector.time_bin_steps_
            threshold = self._time_thresholds[np.minimum(bins, len(self._time_thresholds) - 1)]
        self._t += len(X)
        # Not "score > threshold": a state the detector cannot score (NaN) is unfamiliar.
        ood = ~(score <= threshold)
        n_ood = np.count_nonzero(ood)
        distance, index = _unprojected(len(X))
        if n_ood == 0:
            return X, ood, {"score": score, "distance": distance, "index": index}
        # Line 3: s <- argmin_{s' in D} d(s, s'), for the OOD rows only.
        if self.detector_shares_search:
            distance[ood], index[ood] = dist[ood, 0], idx[ood, 0]
        else:
            dist, idx = self._query(X if n_ood == len(X) else X[ood], 1)
            distance[ood], index[ood] = dist[:, 0], idx[:, 0]
        if np.isinf(distance).any():  # NaN marks the rows left alone; inf, an overflow
            row = int(np.flatnonzero(np.isinf(distance))[0])
            raise IODAError(f"state {row} is too far from the history to project: its distance "
                            f"to D overflows float64 under the {_label(self.search)} search, so "
                            f"no state of D can be told nearest (state: {X[row].tolist()})")
        if n_ood == len(X):
            out = self.history.states[index]
        else:
            out = X.copy()
            out[ood] = self.history.states[index[ood]]
        return out, ood, {"score": score, "distance": distance, "index": index}


    def _query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """`search.query` on validated states (through the tracker for a single state)."""
        if self._tracker is not None and len(X) == 1:
            return self._tracker.query(X, k)
        if self._query_unchecked:
            return self.search.query(X, k, check_input=False)
        return self.search.query(X, k)


def _label(part) -> str:
    """A part's plugin name, for messages and provenance (its class name if it has none)."""
    return getattr(type(part), "name", type(part).__name__)


def _probe(role: str, part, call, dim: int):
    """Run `call` (a part's public method on one state of D), naming the part if it fails."""
    try:
        return call()
    except Exception as exc:  # noqa: BLE001 - any failure here means the part does not fit D
        raise IODAError(f"the {role} {_label(part)} cannot handle states of the history's "
                        f"dimension {dim}: {type(exc).__name__}: {exc}") from exc


def _unprojected(n: int) -> tuple[np.ndarray, np.ndarray]:
    """`distance` (NaN) and `index` (-1) of `n` rows left as they are.

    `empty` + `fill` is `np.full` without its Python-level overhead (~0.5 us a call).
    """
    distance = np.empty(n, dtype=np.float64)
    distance.fill(np.nan)
    index = np.empty(n, dtype=np.int64)
    index.fill(-1)
    return distance, index
