"""Build an :class:`~ioda.core.step.IODA` step from plugin names."""

from __future__ import annotations

from typing import Any

from ioda.core.history import History
from ioda.core.plugins import create
from ioda.core.step import IODA


def build(
    history: History,
    detector: str = "deep_svdd",
    metric: str = "l1",
    search: str = "kdtree",
    *,
    detector_params: dict[str, Any] | None = None,
    metric_params: dict[str, Any] | None = None,
    search_params: dict[str, Any] | None = None,
) -> IODA:
    """Fit a detector, a metric and a search, chosen by name, on ``history``.

    A detector that scores by nearest-neighbour distance (``knn``) is given the
    projection's own search, so a control step queries the index once.

    Example:
        >>> import ioda, numpy as np
        >>> D = ioda.History(np.random.default_rng(0).normal(size=(200, 3)))
        >>> ioda.build(D, "iforest", "l2", "brute").dim
        3
    """
    metric_obj = create("metric", metric, **(metric_params or {})).fit(history.states)
    search_obj = create("search", search, **(search_params or {})).fit(history.states, metric_obj)
    detector_obj = create("detector", detector, **(detector_params or {}))
    if hasattr(detector_obj, "fit_with_search"):
        detector_obj.fit_with_search(history.states, search_obj)
    else:
        detector_obj.fit(history.states)
    return IODA(detector_obj, search_obj, history)
