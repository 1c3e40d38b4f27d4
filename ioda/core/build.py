"""Build an :class:`~ioda.core.step.IODA` step from plugin names."""

from __future__ import annotations

import logging
from typing import Any, Literal

from ioda.core.cache import ArtefactCache, artefact_key, fingerprint
from ioda.core.history import History
from ioda.core.plugins import create, get_plugin
from ioda.core.step import IODA
from ioda.core.validation import IODAError

log = logging.getLogger("ioda")
FALLBACK_SEARCH = "brute"


def build(
    history: History,
    detector: str = "deep_svdd",
    metric: str = "l1",
    search: str = "kdtree",
    *,
    detector_params: dict[str, Any] | None = None,
    metric_params: dict[str, Any] | None = None,
    search_params: dict[str, Any] | None = None,
    on_incompatible: Literal["fallback", "error"] = "fallback",
    cache: ArtefactCache | None = None,
) -> IODA:
    """Fit a detector, a metric and a search, chosen by name, on ``history``.

    A detector that scores by nearest-neighbour distance (``knn``) is given the
    projection's own search, so a control step queries the index once. A metric with
    a ``fit_history`` method is fitted on the whole history (episodes, actions).

    When ``search`` cannot serve ``metric`` natively, ``on_incompatible="fallback"``
    uses exact brute force instead, logs a warning and records it in the step's
    ``search_fallback``; ``"error"`` raises.

    With a ``cache``, fitted artefacts that can save themselves (Deep SVDD, the learned
    metric, faiss indexes) are loaded when an earlier job fitted them on the same
    history with the same parameters. ``step.cache_hits`` lists which were.

    Example:
        >>> import ioda, numpy as np
        >>> D = ioda.History(np.random.default_rng(0).normal(size=(200, 3)))
        >>> ioda.build(D, "iforest", "l2", "brute").dim
        3
    """
    if on_incompatible not in ("fallback", "error"):
        raise IODAError(f"on_incompatible must be 'fallback' or 'error', got {on_incompatible!r}")
    history_key = fingerprint(history) if cache is not None else ""
    hits: list[str] = []

    def fitted(kind, obj, fit, load, *parents):
        if cache is None:
            return fit(), artefact_key(kind, obj.name, obj.get_params(), *parents)
        key = artefact_key(kind, obj.name, obj.get_params(), history_key, *parents)
        result, hit = cache.get_or_fit(kind, obj, key, fit, load)
        if hit:
            hits.append(kind)
        return result, key

    metric_obj = create("metric", metric, **(metric_params or {}))
    fit_metric = (lambda: metric_obj.fit_history(history)) if hasattr(metric_obj, "fit_history") \
        else (lambda: metric_obj.fit(history.states))
    metric_obj, metric_key = fitted("metric", metric_obj, fit_metric,
                                    lambda p: type(metric_obj).load(p))
    fallback = None
    if not get_plugin("search", search).serves(metric_obj) and on_incompatible == "fallback":
        fallback = f"{search}->{FALLBACK_SEARCH}"
        log.warning("search %r cannot serve metric %r (p=%s); falling back to exact %r search",
                    search, metric, metric_obj.p, FALLBACK_SEARCH)
        search, search_params = FALLBACK_SEARCH, None
    search_obj = create("search", search, **(search_params or {}))
    search_obj, search_key = fitted(
        "search", search_obj, lambda: search_obj.fit(history.states, metric_obj),
        lambda p: type(search_obj).load(p, metric_obj), metric_key)
    detector_obj = create("detector", detector, **(detector_params or {}))
    if hasattr(detector_obj, "fit_with_search"):
        detector_obj.fit_with_search(history.states, search_obj)
    else:
        detector_obj, _ = fitted("detector", detector_obj, lambda: detector_obj.fit(history.states),
                                 lambda p: type(detector_obj).load(p))
    step = IODA(detector_obj, search_obj, history)
    step.search_fallback = fallback
    step.cache_hits = hits
    return step
