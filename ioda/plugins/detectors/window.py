"""`window`: flag on an aggregate of the last `w` scores of any inner detector.

One unfamiliar state is often noise; a run of them is a trend. FIPER aggregates its
scores over short windows, and CUSUM is the classic test for a change in a score's
mean. The wrapper composes in config with any registered detector:

    ioda-bench detector=window detector.inner=deep_svdd detector.w=5 detector.aggregate=max

It keeps per-episode state (the last `w` inner scores), which
[`reset`][ioda.plugins.detectors.window.Window.reset] clears; the IODA step calls it when
an episode starts (the controller resets the step). `score(X)` scores each state alone
(a window of one), so a batch of states is scored as the conformance checks expect;
`score_next(X)` scores the rows as the episode's next states, which the step uses.
"""

from __future__ import annotations

from collections import deque
from typing import Any, ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import as_states, check_fitted, check_float, check_int, check_str

AGGREGATES = ("max", "mean", "cusum")


class Window(Detector):
    """The `aggregate` of the inner detector's scores over the last `w` steps of an episode.

    `max` and `mean` aggregate the raw inner scores. `cusum` standardises them by the
    median and spread (median absolute deviation) of the inner scores on D, subtracts
    `drift`, and takes the largest sum over the window's most recent steps, floored at
    0: a one-sided CUSUM restarted `w` steps back.

    The threshold is the `quantile` of the aggregated scores of D's own episodes, each
    run from its start (or conformal, see [ioda.core.calibration][]).

    Args:
        inner: the registered detector whose scores are aggregated.
        w: the window, in steps.
        aggregate: `max`, `mean` or `cusum`.
        inner_params: the inner detector's parameters.
        drift: CUSUM's allowance, in standardised units: steps scoring below it
            lower the sum.
        quantile: the threshold is this quantile of D's aggregated scores.

    Example:
        >>> import ioda, numpy as np
        >>> D = ioda.History(np.random.default_rng(0).normal(size=(300, 2)))
        >>> det = Window(inner="knn", w=3).fit_history(D)
        >>> det.reset(); det.score_next(np.zeros((2, 2))).shape
        (2,)
    """

    name: ClassVar[str] = "window"
    fits_history: ClassVar[bool] = True
    stateful: ClassVar[bool] = True
    # Refitted whole on a grown D: the inner detector by its own fit, then the window's
    # calibration over D's episodes (which every new episode changes).
    extend_strategy: ClassVar[str] = "refit"
    test_params: ClassVar[dict[str, Any]] = {"inner": "knn"}

    def __init__(self, inner: str = "deep_svdd", w: int = 5, aggregate: str = "max",
                 inner_params: dict[str, Any] | None = None, drift: float = 0.5,
                 quantile: float = 0.99):
        super().__init__(quantile=quantile)
        self.inner, self.w, self.aggregate = inner, w, aggregate
        self.inner_params, self.drift = inner_params, drift

    def fit(self, X, y=None) -> Window:
        """Fit on the states `X` taken as one episode; returns `self` (see `fit_history`)."""
        from ioda.core.history import History

        return self.fit_history(History(as_states(X, name="history", min_rows=2)))

    def fit_history(self, history, policy=None) -> Window:
        """Fit the inner detector on `history` (with `policy` if it needs one), then calibrate."""
        from ioda.core.plugins import create  # here: the plugin manager imports this module

        X = self._check_history(history.states)
        check_int("w", self.w, low=1, owner=self)
        check_str("aggregate", self.aggregate, choices=AGGREGATES, owner=self)
        check_float("drift", self.drift, owner=self)
        if self.inner_params is not None and not isinstance(self.inner_params, dict):
            raise IODAError(f"window: inner_params must be a mapping or null, got {self.inner_params!r}")
        inner = create("detector", check_str("inner", self.inner, owner=self),
                       **dict(self.inner_params or {}))
        traits = type(inner)
        if traits.fits_history or traits.needs_policy:
            inner.fit_history(history, policy)
        else:
            inner.fit(X)
        self.inner_ = inner
        self.policy_ = policy  # kept for a refit on a grown D (IODA.extend)
        # The inner's own scores of D where it keeps one per state (knn's leave-self-out
        # ones), else its scores of D's states.
        own = getattr(inner, "decision_scores_", None)
        base = (np.asarray(own, dtype=np.float64) if own is not None and len(own) == len(X)
                else np.asarray(inner.score(X), dtype=np.float64))
        self.center_ = float(np.median(base))
        spread = float(np.median(np.abs(base - self.center_)))
        self.scale_ = spread if spread > 0 else float(np.std(base)) or 1.0
        self._buffer: deque[float] = deque(maxlen=self.w)
        # D's own episodes, each run from its start as a control loop runs one.
        scores = np.empty(len(X))
        for ep in np.unique(history.episode_ids):
            rows = np.flatnonzero(history.episode_ids == ep)
            self.reset()
            scores[rows] = self._running(base[rows])
        self.reset()
        self.decision_scores_ = scores
        self.threshold_ = float(np.quantile(scores, self.quantile))
        return self

    def reset(self) -> None:
        """Start an episode: forget the last `w` scores."""
        if hasattr(self, "_buffer"):
            self._buffer.clear()

    def _aggregate(self, window: np.ndarray) -> float:
        if self.aggregate == "max":
            return float(window.max())
        if self.aggregate == "mean":
            return float(window.mean())
        z = (window - self.center_) / self.scale_ - self.drift
        return float(max(0.0, np.cumsum(z[::-1]).max()))  # the largest sum of the latest steps

    def _score(self, X: np.ndarray) -> np.ndarray:
        inner = np.asarray(self.inner_.score(X), dtype=np.float64)
        return np.array([self._aggregate(inner[i:i + 1]) for i in range(len(X))])

    def score_next(self, X) -> np.ndarray:
        """The aggregated scores of the rows of `X`, each after the episode's states before it."""
        check_fitted(self, "threshold_")
        return self._running(np.asarray(self.inner_.score(as_states(X, self.dim_)), dtype=np.float64))

    def _running(self, inner_scores: np.ndarray) -> np.ndarray:
        out = np.empty(len(inner_scores))
        for i, s in enumerate(inner_scores):
            self._buffer.append(float(s))
            out[i] = self._aggregate(np.fromiter(self._buffer, dtype=np.float64))
        return out


@hookimpl
def register_detectors():
    return [Window]
