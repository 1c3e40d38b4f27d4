"""Build an [`IODA`][ioda.core.step.IODA] step from plugin names: all fitting happens here."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any, Literal

from ioda.core.base import Component
from ioda.core.cache import ArtefactCache, artefact_key, fingerprint, key_params
from ioda.core.calibration import Calibration, split_episodes
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.plugins import create, get_plugin
from ioda.core.step import IODA, check_history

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
    track: bool = True,
    calibration: Calibration | dict[str, Any] | None = None,
    policy: Callable | None = None,
) -> IODA:
    """Fit a detector, a metric and a search, chosen by name, on `history`.

    Only the plugins' public methods and declared abilities are used:

    - the metric is fitted with `fit(history.states)`, or `fit_history(history)` when
      it declares `fits_history` (the learned metric: episodes and actions);
    - the search with `fit(history.states, metric)`;
    - the detector with `fit(history.states)`, or, when it declares `shares_search`
      (`knn`), with `fit_with_search(history.states, search)`: it then scores
      through the projection's own search, so a control step queries the index once
      (the step's `provenance["detector_shares_search"]` says so).

    When `search` cannot serve `metric` natively, `on_incompatible="fallback"` uses
    exact brute force instead, logs a warning and records it in the step's
    `provenance["search_fallback"]`; `"error"` raises.

    With a `cache`, fitted artefacts of plugins that declare `cacheable` (Deep SVDD,
    the learned metric, faiss indexes) are loaded when an earlier job fitted them on the
    same history with the same parameters; `provenance["cache_hits"]` lists which were.

    `track` is passed to [`IODA`][ioda.core.step.IODA]: False opts out of the search's
    tracker (which only speeds up states given step after step).

    `calibration` ([Calibration][ioda.core.calibration.Calibration], or a mapping of its
    fields): by default the detector's own quantile of its scores on D, as always. With
    `method="conformal"`, the detector (not the metric nor the search: IODA still
    projects onto all of D) is fitted on D less a seeded draw of held-out episodes, and
    its threshold calibrated on those ([Detector.calibrate][ioda.core.base.Detector.calibrate]);
    a detector that shares the search is then fitted on its own index, and a `baseline`
    keeps its threshold. `provenance["calibration"]` records what was done.

    `policy`: the policy (`obs -> action` on a batch), handed to a detector that
    declares `fits_history` or `needs_policy` (`fit_history(history, policy)`); one that
    needs it and has none raises, naming it.

    Example:
        >>> import ioda, numpy as np
        >>> D = ioda.History(np.random.default_rng(0).normal(size=(200, 3)))
        >>> ioda.build(D, "iforest", "l2", "brute").dim
        3
    """
    if on_incompatible not in ("fallback", "error"):
        raise IODAError(f"on_incompatible must be 'fallback' or 'error', got {on_incompatible!r}")
    check_history(history)
    calibration = Calibration.of(calibration)
    history_key = fingerprint(history) if cache is not None else ""
    hits: list[str] = []

    def fitted(kind: str, obj: Component, fit: Callable[[], Any], load: Callable[[Any], Any],
               *parents: str, on: History = history) -> tuple[Any, str]:
        if cache is None:
            return fit(), artefact_key(kind, obj.name, key_params(obj), *parents)
        fit_key = history_key if on is history else fingerprint(on)
        key = artefact_key(kind, obj.name, key_params(obj), fit_key, *parents)
        result, hit = cache.get_or_fit(kind, obj, key, fit, load)
        if hit:
            hits.append(kind)
        return result, key

    metric_obj = create("metric", metric, **(metric_params or {}))
    fit_metric = (lambda: metric_obj.fit_history(history)) if type(metric_obj).fits_history \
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
    search_obj, _ = fitted("search", search_obj, lambda: search_obj.fit(history.states, metric_obj),
                           lambda p: type(search_obj).load(p, metric_obj), metric_key)
    detector_obj = create("detector", detector, **(detector_params or {}))
    traits = type(detector_obj)
    fit_on, held_out = history, None
    if calibration.conformal and not traits.baseline:
        fit_on, held_out = split_episodes(history, calibration)
    shares = traits.shares_search and held_out is None
    if traits.fits_history or traits.needs_policy:  # the policy is not in the cache key
        detector_obj = detector_obj.fit_history(fit_on, policy)
    elif shares:  # fitted through the search just built: nothing of its own to cache
        detector_obj = detector_obj.fit_with_search(history.states, search_obj)
    else:
        detector_obj, _ = fitted("detector", detector_obj, lambda: detector_obj.fit(fit_on.states),
                                 lambda p: traits.load(p), on=fit_on)
    if held_out is not None:
        detector_obj.calibrate(held_out, calibration)
    return IODA(detector_obj, search_obj, history, metric=metric_obj,
                detector_shares_search=shares, search_fallback=fallback, cache_hits=hits,
                track=track, calibration=calibration.record(), policy=policy)
