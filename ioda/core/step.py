"""The IODA step: Algorithm 1 of the paper, lines 2-4.

    if s is OOD:
        s <- argmin_{s' in D} d(s, s')

Everything around it (the policy, the user, the environment) lives in
:mod:`ioda.core.controller`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ioda.core.base import Detector, Metric, Search
from ioda.core.history import History
from ioda.core.validation import IODAError, as_states


class IODA:
    """Replace out-of-distribution states by the nearest familiar state of the history.

    Args:
        detector: fitted on ``history.states`` (fitted here if not yet).
        search: fitted on ``history.states`` under the metric (fitted here if not yet).
        history: the states D the user has seen.
        metric: the metric to fit ``search`` with, when ``search`` is not fitted yet.

    When the detector scores states by their distances to D through the very same
    search (the ``knn`` detector built by :func:`ioda.build`), one query gives both the
    score and the projection.

    Example:
        >>> import ioda, numpy as np
        >>> D = ioda.History(np.random.default_rng(0).normal(size=(500, 2)))
        >>> step = ioda.build(D, detector="knn", metric="l1", search="brute")
        >>> states, ood, info = step.imagine(np.array([9.0, 9.0]))
        >>> bool(ood[0]), states.shape
        (True, (1, 2))
    """

    def __init__(self, detector: Detector, search: Search, history: History,
                 metric: Metric | None = None):
        if not isinstance(history, History):
            raise IODAError(f"history must be an ioda.History, got {type(history).__name__}")
        if len(history) < 2:
            raise IODAError(f"the history must hold at least 2 states, got {len(history)}")
        self.history = history
        if getattr(search, "metric_", None) is None:
            if metric is None:
                raise IODAError("search is not fitted; pass the metric to fit it with")
            if getattr(metric, "dim_", None) is None:
                metric.fit(history.states)
            search.fit(history.states, metric)
        if getattr(detector, "threshold_", None) is None:
            detector.fit(history.states)
        if detector.dim_ != history.dim or search.dim_ != history.dim:
            raise IODAError(
                f"detector (d={detector.dim_}) and search (d={search.dim_}) must be fitted on "
                f"states of the history's dimension {history.dim}"
            )
        self.detector = detector
        self.search = search
        self.metric = search.metric_
        self._shared = getattr(detector, "search_", None) is search
        self.search_fallback: str | None = None  # set by ioda.build when it swapped the search
        self.cache_hits: list[str] = []  # set by ioda.build: artefacts loaded from its cache

    @property
    def dim(self) -> int:
        """The state dimension."""
        return self.history.dim

    def imagine(self, states) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
        """The states the policy should see, and which real states were out of distribution.

        Args:
            states: ``(n, d)`` real states, or one ``(d,)`` state.

        Returns:
            ``(states_for_policy, is_ood, info)``: ``(n, d)`` states where OOD rows are
            replaced by their nearest state of D; ``(n,)`` bool; and ``info`` with
            ``score`` ``(n,)``, ``distance`` ``(n,)`` and ``index`` ``(n,)`` of the imagined
            state (NaN and -1 for in-distribution rows).
        """
        X = as_states(states, self.dim)  # validated once: the components' private methods skip it
        # Line 2 of Algorithm 1: is s out of distribution?
        score, nearest = self._detect(X)
        ood = score > self.detector.threshold_
        n_ood = np.count_nonzero(ood)
        distance, index = _unprojected(len(X))
        if n_ood == 0:
            return X, ood, {"score": score, "distance": distance, "index": index}
        # Line 3: s <- argmin_{s' in D} d(s, s'), for the OOD rows only.
        if nearest is None:
            dist, idx = self.search._query(X if n_ood == len(X) else X[ood], 1)
            distance[ood], index[ood] = dist[:, 0], idx[:, 0]
        else:
            distance[ood], index[ood] = nearest[0][ood], nearest[1][ood]
        if n_ood == len(X):
            out = self.history.states[index]
        else:
            out = X.copy()
            out[ood] = self.history.states[index[ood]]
        return out, ood, {"score": score, "distance": distance, "index": index}

    def _detect(self, X: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """OOD scores, and each row's nearest state of D when the detector found it on the way."""
        if self._shared:  # knn: one query gives the score and the projection
            dist, idx = self.search._query(X, self.detector.k)
            return self.detector.score_from_distances(dist), (dist[:, 0], idx[:, 0])
        return self.detector._score(X), None


def _unprojected(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``distance`` (NaN) and ``index`` (-1) of ``n`` rows left as they are.

    ``empty`` + ``fill`` is ``np.full`` without its Python-level overhead (~0.5 us a call).
    """
    distance = np.empty(n, dtype=np.float64)
    distance.fill(np.nan)
    index = np.empty(n, dtype=np.int64)
    index.fill(-1)
    return distance, index
