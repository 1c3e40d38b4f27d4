"""The IODA step: Algorithm 1 of the paper, lines 2-4.

    if s is OOD:
        s <- argmin_{s' in D} d(s, s')

Everything around it (the policy, the user, the environment) lives in
[`ioda.core.controller`][ioda.core.controller].
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ioda.core.base import Detector, Metric, Search, takes_check_input
from ioda.core.errors import IODAError
from ioda.core.extend import BufferedSearch, following, refitted, strategy_of, unbuffered
from ioda.core.history import History, concatenated, renumbered
from ioda.core.validation import as_states, check_bool, check_int, is_fitted

# While a refit runs in the background, the interpreter hands the GIL to the control
# thread at least this often (seconds; Python's default is 0.005).
BACKGROUND_SWITCH_INTERVAL = 1e-4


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
            [Calibration][ioda.core.calibration.Calibration]); recorded, and reused when
            [`extend`][ioda.core.step.IODA.extend] recalibrates.
        policy: the policy a `needs_policy` detector was fitted with, for `extend`'s
            refits (otherwise the detector's own `policy_`, where it keeps one).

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
                 track: bool = True, calibration: dict[str, Any] | None = None,
                 policy: Callable | None = None):
        check_history(history)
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
        self.metric = metric
        self.detector_shares_search = bool(detector_shares_search)
        self.search_fallback = search_fallback
        self.cache_hits = list(cache_hits)
        self.calibration = dict(calibration or {"method": "quantile"})
        self.policy = policy
        strategy_of(detector)  # an unknown extend_strategy is refused at once, by name
        self._track = bool(track)
        self._t = 0  # steps since reset, for time-varying thresholds
        self._lock = threading.Lock()  # guards swapping `_live`; queries never take it
        self._worker: threading.Thread | None = None
        self._error: BaseException | None = None
        self._live = _Live(history, None, search, detector, self.detector_shares_search,
                           track, int(history.episode_ids.max()) + 1)

    @property
    def history(self) -> History:
        """The states D the step serves, grown by [`extend`][ioda.core.step.IODA.extend]."""
        return self._live.full_history()

    @property
    def search(self) -> Search:
        """The search over D (after `extend`, until the background swap: the old index
        plus a [BufferedSearch][ioda.core.extend.BufferedSearch] of the new states)."""
        return self._live.search

    @property
    def detector(self) -> Detector:
        """The fitted detector that serves now."""
        return self._live.detector

    @property
    def _k(self) -> int:
        """Neighbours a shared query reads (1 unless the detector shares the search)."""
        return self._live.k

    @property
    def tracking(self) -> bool:
        """Whether single states are projected through the search's tracker."""
        return self._live.tracker is not None

    def reset(self) -> None:
        """Start an episode: forget the states of the last one (the tracker's, a stateful
        detector's) and restart the time of time-varying thresholds."""
        live = self._live
        if live.tracker is not None:
            live.tracker.reset()
        if live.stateful:
            live.detector.reset()
        self._t = 0

    @property
    def dim(self) -> int:
        """The state dimension."""
        return self._live.base.dim

    @property
    def pending(self) -> bool:
        """Whether background work of [`extend`][ioda.core.step.IODA.extend] is still running."""
        return self._worker is not None

    def extend(self, rollouts, *, background: bool = True) -> IODA:
        """Grow D by `rollouts`: new states are served at once, the parts follow.

        At once, on the calling thread (cost: the new states only): the new episodes
        join D under fresh episode ids
        ([History.extended][ioda.core.history.History.extended]), the search answers over
        the grown D exactly (the old index plus an exact buffer of the new states), and a
        detector whose `extend_strategy` is `"exact"` (knn sharing the search) scores
        through it. Then, in a background thread (or before returning, with
        `background=False`), the search grows (`Search.grown`: insertion where it
        `inserts`, else a rebuild), the detector is refitted (or updated, if
        `"incremental"`) on the grown D with its threshold recalibrated as before
        (`calibration`), and both are swapped in together. Queries meanwhile are served
        by what was there; the swap replaces one reference under a lock, so a concurrent
        [`imagine`][ioda.core.step.IODA.imagine] sees the old parts or the new, never a
        mix. More extensions during a refit are buffered and followed by another refit.
        A stateful detector swapped in starts its window afresh. The metric stays as
        fitted: it defines what "nearest" means.

        Args:
            rollouts: a [History][ioda.core.history.History] of the new episodes, or
                `(n, d)` states (one episode).
            background: False does the refit before returning (the step then equals one
                built on the grown D).

        Returns:
            The step itself. [`wait`][ioda.core.step.IODA.wait] blocks until the
            background work is done.

        Raises:
            IODAError: for states of another dimension, NaN, no rows, or fields the
                history records and the rollouts do not (or the reverse).
        """
        check_bool("background", background, owner="IODA.extend")
        new = rollouts if isinstance(rollouts, History) else History(rollouts)
        with self._lock:
            self._raise_failure()
            live = self._live
            new = renumbered(new, live.next_episode, live.base)
            side = new if live.side is None else concatenated([live.side, new])
            self._live = live.with_side(side, self._metric())
            if self._worker is None:
                self._worker = threading.Thread(target=self._follow, name="ioda-extend",
                                                daemon=True)
                self._worker.start()
        if not background:
            self.wait()
        return self

    def wait(self, timeout: float | None = None) -> bool:
        """Block until `extend`'s background work is done (or `timeout` seconds pass).

        Returns:
            True when it is done.

        Raises:
            IODAError: when the background refit failed, with its cause.
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        while (worker := self._worker) is not None:
            worker.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
            if worker.is_alive():
                break
        with self._lock:
            self._raise_failure()
        return not self.pending

    def _metric(self) -> Metric:
        """The fitted metric the search serves (given, or the search's own `metric_`)."""
        metric = self.metric if self.metric is not None else getattr(
            unbuffered(self._live.search), "metric_", None)
        if metric is None:
            raise IODAError("extend needs the step's metric: build the step with ioda.build, or "
                            "give IODA(metric=...) the metric its search was fitted with")
        return metric

    def _raise_failure(self) -> None:
        if self._error is not None:
            exc, self._error = self._error, None
            raise IODAError(f"extending the step failed in the background: "
                            f"{type(exc).__name__}: {exc}") from exc

    def _follow(self) -> None:
        """Grow the search and refit the detector until they cover every extension."""
        interval = sys.getswitchinterval()
        sys.setswitchinterval(min(interval, BACKGROUND_SWITCH_INTERVAL))
        try:
            while True:
                with self._lock:
                    live = self._live
                    if live.side is None:
                        self._worker = None
                        return
                grown = concatenated([live.base, live.side])
                base_search = unbuffered(live.search)
                search = base_search.grown(grown.states, self._metric(), len(live.base))
                detector = refitted(live.detector, grown, search,
                                    shares=self.detector_shares_search,
                                    calibration=self.calibration, new_states=live.side.states,
                                    policy=self.policy)
                with self._lock:
                    self._live = self._live.caught_up(grown, search, detector, self._metric())
        except BaseException as exc:  # noqa: BLE001 - reported by wait() and the next extend
            with self._lock:  # the buffered search keeps serving the grown D
                self._error = exc
                self._worker = None
        finally:
            sys.setswitchinterval(interval)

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
        live = self._live  # one read: an extend's swap gives the next call the new parts
        detector = live.detector
        X = as_states(states, live.dim)
        # Line 2 of Algorithm 1: is s out of distribution?
        if live.shares:  # knn: one query gives the score and the projection
            dist, idx = live.query(X, live.k)
            score = detector.score_from_distances(dist)
        elif live.stateful:  # the rows are the episode's next states
            score = detector.score_next(X)
        elif live.score_unchecked:
            score = detector.score(X, check_input=False)
        else:
            score = detector.score(X)
        if live.time_thresholds is None:
            threshold = detector.threshold_
        else:
            bins = (self._t + np.arange(len(X))) // detector.time_bin_steps_
            threshold = live.time_thresholds[np.minimum(bins, len(live.time_thresholds) - 1)]
        self._t += len(X)
        # Not "score > threshold": a state the detector cannot score (NaN) is unfamiliar.
        ood = ~(score <= threshold)
        n_ood = np.count_nonzero(ood)
        distance, index = _unprojected(len(X))
        if n_ood == 0:
            return X, ood, {"score": score, "distance": distance, "index": index}
        # Line 3: s <- argmin_{s' in D} d(s, s'), for the OOD rows only.
        if live.shares:
            distance[ood], index[ood] = dist[ood, 0], idx[ood, 0]
        else:
            dist, idx = live.query(X if n_ood == len(X) else X[ood], 1)
            distance[ood], index[ood] = dist[:, 0], idx[:, 0]
        if np.isinf(distance).any():  # NaN marks the rows left alone; inf, an overflow
            row = int(np.flatnonzero(np.isinf(distance))[0])
            raise IODAError(f"state {row} is too far from the history to project: its distance "
                            f"to D overflows float64 under the {_label(live.search)} search, so "
                            f"no state of D can be told nearest (state: {X[row].tolist()})")
        if n_ood == len(X):
            out = live.rows(index)
        else:
            out = X.copy()
            out[ood] = live.rows(index[ood])
        return out, ood, {"score": score, "distance": distance, "index": index}


class _Live:
    """What one `imagine` call reads, swapped whole by `extend` (never changed in place).

    `base` is the history the search was fitted on; `side`, the states added since (an
    exact buffer of the search) or None.
    """

    def __init__(self, base: History, side: History | None, search: Search,
                 detector: Detector, shares: bool, track: bool, next_episode: int):
        self.base, self.side, self.search, self.detector = base, side, search, detector
        self.shares, self.track, self.next_episode = shares, track, next_episode
        self.dim = base.dim
        self.n_base = len(base)
        self.stateful = bool(type(detector).stateful)
        self.time_thresholds = detector.time_thresholds_
        # A state is validated once per step; the parts skip it where they can.
        self.score_unchecked = takes_check_input(detector.score)
        self.query_unchecked = takes_check_input(search.query)
        self.k = int(detector.k) if shares else 1
        self.tracker = search.tracker() if track and type(unbuffered(search)).tracks else None
        self._full = base if side is None else None

    def full_history(self) -> History:
        """`base` then `side` (concatenated once, on first use)."""
        if self._full is None:
            self._full = concatenated([self.base, self.side])
        return self._full

    def with_side(self, side: History, metric: Metric) -> _Live:
        """This state with `side` (all states after `base`) buffered into the search."""
        search = BufferedSearch(unbuffered(self.search), side.states, metric, self.n_base)
        detector = following(self.detector, search, self.shares) if strategy_of(
            self.detector) == "exact" else self.detector
        return _Live(self.base, side, search, detector, self.shares, self.track,
                     int(side.episode_ids.max()) + 1)

    def caught_up(self, grown: History, search: Search, detector: Detector,
                  metric: Metric) -> _Live:
        """This state once `search` and `detector` cover `grown` (a prefix of this D)."""
        extra = None if self.side is None or len(self.base) + len(self.side) == len(grown) \
            else _tail(self.side, len(grown) - len(self.base))
        live = _Live(grown, None, search, detector, self.shares, self.track, self.next_episode)
        return live if extra is None else live.with_side(extra, metric)

    def rows(self, index: np.ndarray) -> np.ndarray:
        """The states of D at `index` (base or side)."""
        if self.side is None:
            return self.base.states[index]
        out = np.empty((len(index), self.dim))
        low = index < self.n_base
        out[low] = self.base.states[index[low]]
        out[~low] = self.side.states[index[~low] - self.n_base]
        return out

    def query(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """`search.query` on validated states (through the tracker for a single state)."""
        if self.tracker is not None and len(X) == 1:
            return self.tracker.query(X, k)
        if self.query_unchecked:
            return self.search.query(X, k, check_input=False)
        return self.search.query(X, k)


def _tail(history: History, start: int) -> History:
    """The rows of `history` from `start` on."""
    return History(*(None if a is None else a[start:] for a in
                     (history.states, history.episode_ids, history.next_states, history.actions)))


def _label(part) -> str:
    """A part's plugin name, for messages and provenance (its class name if it has none)."""
    part = unbuffered(part)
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
