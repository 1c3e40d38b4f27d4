"""k-nearest-neighbour distance as an OOD score, sharing the projection's index."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ioda.core.base import Detector, Search, takes_check_input
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.plugins import create
from ioda.core.validation import check_int, check_seed, check_str


class KNN(Detector):
    """Score = distance from a state to its k-th nearest state of D under the metric.

    It declares `shares_search`: built by [`ioda.build`][ioda.core.build.build], it is
    fitted with `fit_with_search` on the projection's search, so one query gives both
    the score and the imagined state (and its own `metric` and `search` are not used).
    Fitted alone with `fit`, it builds its own `metric` and `search` by name.

    Args:
        k: which neighbour's distance is the score.
        metric: metric name, when not sharing a search.
        search: search name, when not sharing a search.
        quantile: the threshold is this quantile of the scores on D.
        calibration_size: how many states of D (drawn at random) calibrate the
            threshold; each is scored against the rest of D, and `decision_scores_`
            holds their scores.
        seed: seed of that draw.
    """

    name: ClassVar[str] = "knn"
    shares_search: ClassVar[bool] = True
    extend_strategy: ClassVar[str] = "exact"  # shares the step's search: exact over a grown D

    def __init__(self, k: int = 5, metric: str = "l1", search: str = "kdtree",
                 quantile: float = 0.99, calibration_size: int = 10_000, seed: int = 0):
        super().__init__(quantile=quantile)
        self.k, self.metric, self.search = k, metric, search
        self.calibration_size, self.seed = calibration_size, seed

    def _fit(self, X: np.ndarray) -> None:
        self._check_params(len(X))
        metric = create("metric", check_str("metric", self.metric, owner=self)).fit(X)
        self._use(X, create("search", self.search).fit(X, metric))

    def fit_with_search(self, X, search: Search) -> KNN:
        """Fit through an already fitted `search` over `X` (shared with the projection)."""
        X = self._check_history(X)
        self._check_params(len(X))
        self._use(X, search)
        return self._calibrate(X)

    def _check_params(self, n: int) -> None:
        check_int("k", self.k, low=1, high=n - 1, owner=self)
        check_str("search", self.search, owner=self)
        check_int("calibration_size", self.calibration_size, low=1, owner=self)
        check_seed(self.seed, owner=self)

    def _use(self, X: np.ndarray, search: Search) -> None:
        self.search_ = search
        self._query_unchecked = takes_check_input(search.query)

    def _training_scores(self, X: np.ndarray) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        rows = np.arange(len(X))
        if len(X) > self.calibration_size:
            rows = rng.choice(len(X), size=self.calibration_size, replace=False)
        # Ask for one extra neighbour: each calibration state finds itself first.
        dist, idx = self.search_.query(X[rows], k=self.k + 1)
        if idx.max() >= len(X):
            raise IODAError(f"the search returned index {idx.max()}, but the history has "
                            f"{len(X)} states: it must index exactly this history")
        return dist[:, self.k]

    def score_from_distances(self, distances: np.ndarray) -> np.ndarray:
        """The score from the `(n, >=k)` neighbour distances of a shared query."""
        return distances[:, self.k - 1]

    def _score(self, X: np.ndarray) -> np.ndarray:
        if self._query_unchecked:  # X is validated already
            dist, _ = self.search_.query(X, self.k, check_input=False)
        else:
            dist, _ = self.search_.query(X, self.k)
        return dist[:, self.k - 1]


@hookimpl
def register_detectors():
    return [KNN]
