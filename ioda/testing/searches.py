"""The checks of the [`Search`][ioda.core.base.Search] contract, one function per rule, against brute force.

[search_checks][ioda.testing.searches.search_checks] yields the ones that apply, on one
[SearchCase][ioda.testing.searches.SearchCase]; [ioda.testing][] says what each takes.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator

import numpy as np

from ioda.core.base import Metric, Search
from ioda.core.errors import IODAError
from ioda.core.plugins import create, get_plugin, registry
from ioda.core.synthetic import far_states, outward_walks, trajectories
from ioda.testing.common import Check, PluginCase, case_of, check_clone, check_name, expect_error, named


class SearchCase(PluginCase):
    """A search to check, with a synthetic history, queries near and far, and walks out of D.

    The search and `params` are taken as by [PluginCase][ioda.testing.common.PluginCase].

    Args:
        metrics: names of the metrics to check with (default: every registered one).
        dim: state dimension of the synthetic history.
        seed: seed of the synthetic history and queries.
        min_recall: the recall@1 an approximate search must reach.
    """

    base = Search

    def __init__(self, search, *, params: dict | None = None, metrics: list[str] | None = None,
                 dim: int = 4, seed: int = 0, min_recall: float = 0.9):
        super().__init__(search, params)
        self.metrics, self.dim, self.min_recall = metrics, dim, min_recall
        self.history = trajectories(1500, dim, steps=50, seed=seed)
        rng = np.random.default_rng(seed)
        Q = self.history.states[rng.choice(len(self.history), 100)] + rng.normal(scale=0.05,
                                                                                  size=(100, dim))
        self.Q = np.concatenate([Q, far_states(self.history, 20, seed=seed)])
        self.walks = outward_walks(self.history, 4, 25, seed=seed)  # control-loop order, D to far
        self._fitted: dict[str, tuple[Search, np.ndarray, np.ndarray]] = {}

    @functools.cached_property
    def by_serving(self) -> tuple[dict[str, Metric], dict[str, Metric]]:
        """The fitted metrics the search serves, and those it does not, by name."""
        names = self.metrics if self.metrics is not None else list(registry("metric"))
        served, unserved = {}, {}
        for name in names:
            metric = create("metric", name, **get_plugin("metric", name).test_params)
            metric.fit(self.history.states)
            (served if self.cls.serves(metric) else unserved)[name] = metric
        return served, unserved

    def fitted(self, name: str) -> tuple[Search, np.ndarray, np.ndarray]:
        """The search fitted under metric ``name``, and its ``query(Q, k=3)`` (computed once)."""
        if name not in self._fitted:
            s = self.fresh()
            s.fit(self.history.states, self.by_serving[0][name])
            dist, idx = s.query(self.Q, k=3)
            self._fitted[name] = s, np.asarray(dist), np.asarray(idx)
        return self._fitted[name]

    def each_served(self):
        """``(name, metric, search, dist, idx)`` for every metric the search serves."""
        for name, metric in self.by_serving[0].items():
            yield (name, metric, *self.fitted(name))

    def brute(self, metric: Metric, queries: np.ndarray) -> np.ndarray:
        """The exact nearest distances of ``queries`` to D under ``metric``."""
        return create("search", "brute").fit(self.history.states, metric).query(queries, k=1)[0][:, 0]


def _case(search, options) -> SearchCase:
    return case_of(search, SearchCase, options)


def check_serves_some_metric(search, **options) -> None:
    """The search serves at least one of the metrics."""
    case = _case(search, options)
    if not case.by_serving[0]:
        names = list(case.by_serving[1])
        raise AssertionError(f"search {case.cls.name!r} serves none of the metrics {names}")


def check_refuses_unserved_metrics(search, **options) -> None:
    """Fitting on a metric the search does not serve raises [ioda.IODAError][]."""
    case = _case(search, options)
    for name, metric in case.by_serving[1].items():
        expect_error(IODAError, lambda metric=metric: case.fresh().fit(case.history.states, metric),
                     f"fitting on unsupported metric {name!r} must raise IODAError")


def check_fit_returns_self(search, **options) -> None:
    """``fit`` returns the search, under every metric it serves."""
    case = _case(search, options)
    for name, metric in case.by_serving[0].items():
        s = case.fresh()
        if s.fit(case.history.states, metric) is not s:
            raise AssertionError(f"[{name}] fit must return self")


def check_query_shapes_and_order(search, **options) -> None:
    """``query(Q, k)`` gives two ``(n, k)`` arrays, nearest first, indexing the history."""
    case = _case(search, options)
    n = len(case.Q)
    for name, _, _, dist, idx in case.each_served():
        if dist.shape != (n, 3) or idx.shape != (n, 3):
            raise AssertionError(f"[{name}] query(k=3) must return two ({n}, 3) arrays")
        if (np.diff(dist, axis=1) < -1e-9).any():
            raise AssertionError(f"[{name}] distances must be sorted nearest first")
        if idx.min() < 0 or idx.max() >= len(case.history):
            raise AssertionError(f"[{name}] indices must index the history")


def check_distances_match_metric(search, **options) -> None:
    """The returned distances are the metric's distances to the returned states."""
    case = _case(search, options)
    for name, metric, _, dist, idx in case.each_served():
        recomputed = metric.distance(case.Q, case.history.states[idx[:, 0]])
        if not np.allclose(recomputed, dist[:, 0], rtol=1e-4, atol=1e-6):
            raise AssertionError(f"[{name}] returned distances must match the metric")


def check_matches_brute_force(search, **options) -> None:
    """An exact search finds brute force's nearest distances; an approximate one reaches ``min_recall``."""
    case = _case(search, options)
    for name, metric, s, dist, _ in case.each_served():
        truth = case.brute(metric, case.Q)
        if s.exact:
            if not np.allclose(dist[:, 0], truth, rtol=1e-4, atol=1e-6):
                worst = np.abs(dist[:, 0] - truth).max()
                raise AssertionError(f"[{name}] exact search differs from brute force by {worst}")
        else:
            recall = np.isclose(dist[:, 0], truth, rtol=1e-4, atol=1e-6).mean()
            if recall < case.min_recall:
                raise AssertionError(f"[{name}] recall@1 {recall:.3f} < {case.min_recall}")


def check_walks_match_brute_force(search, **options) -> None:
    """One state at a time along walks out of D (the far states an OOD step projects), as brute force."""
    case = _case(search, options)
    flat = case.walks.reshape(-1, case.dim)
    for name, metric, s, _, _ in case.each_served():
        truth = case.brute(metric, flat)
        got = np.array([s.query(q, k=1)[0][0, 0] for q in flat])
        hit = np.isclose(got, truth, rtol=1e-4, atol=1e-6)
        if s.exact and not hit.all():
            raise AssertionError(f"[{name}] exact search differs from brute force on walks "
                                 f"out of D by {np.abs(got - truth).max()}")
        if not s.exact and hit.mean() < case.min_recall:
            raise AssertionError(f"[{name}] recall@1 on walks out of D {hit.mean():.3f} "
                                 f"< {case.min_recall}")


def check_tracker_matches_query(search, **options) -> None:
    """A search declaring ``tracks``: its tracker answers as ``query`` does, along walks and for a batch."""
    case = _case(search, options)
    for name, _, s, _, _ in case.each_served():
        tracker = s.tracker()
        for walk in case.walks:
            tracker.reset()
            for step, q in enumerate(walk):
                k = 1 + step % 3
                got, want = tracker.query(q[None], k), s.query(q[None], k)
                if not (np.array_equal(got[1], want[1]) and np.allclose(got[0], want[0],
                                                                        rtol=1e-12, atol=0)):
                    raise AssertionError(f"[{name}] the tracker's answer at step {step} of a "
                                         "walk differs from query's")
        got, want = tracker.query(case.Q, 2), s.query(case.Q, 2)
        if not (np.array_equal(got[1], want[1]) and np.allclose(got[0], want[0])):
            raise AssertionError(f"[{name}] the tracker's answer to a batch differs from query's")


def check_single_query(search, **options) -> None:
    """A single ``(d,)`` query behaves as a batch of one."""
    case = _case(search, options)
    for name, _, s, dist, _ in case.each_served():
        single = s.query(case.Q[0], k=1)
        if np.shape(single[0]) != (1, 1) or not np.isclose(single[0][0, 0], dist[0, 0], rtol=1e-5):
            raise AssertionError(f"[{name}] a single (d,) query must behave as a batch of one")


def check_nan_query_refused(search, **options) -> None:
    """A NaN query raises [ioda.IODAError][]."""
    case = _case(search, options)
    bad = case.Q[:2].copy()
    bad[0, 1] = np.nan
    for name, _, s, _, _ in case.each_served():
        expect_error(IODAError, lambda s=s: s.query(bad), f"[{name}] a NaN query must raise IODAError")


def check_k_too_large_refused(search, **options) -> None:
    """A ``k`` larger than the history raises [ioda.IODAError][]."""
    case = _case(search, options)
    for name, _, s, _, _ in case.each_served():
        expect_error(IODAError, lambda s=s: s.query(case.Q[:1], k=len(case.history) + 1),
                     f"[{name}] k larger than the history must raise IODAError")


def search_checks(search, *, params: dict | None = None, metrics: list[str] | None = None,
                  dim: int = 4, seed: int = 0, min_recall: float = 0.9) -> Iterator[Check]:
    """The named checks of the [`Search`][ioda.core.base.Search] contract that apply, against brute force.

    For each registered metric (or each of `metrics`), built with its `test_params`,
    that the search declares it can serve,
    the nearest distances of an exact search must equal brute force's and an
    approximate one must reach `min_recall` at k=1, on states next to D, far from it,
    and one at a time along walks out of D (the states an OOD step projects); outputs
    are `(n, k)`, sorted nearest first, with valid indices whose recomputed distances
    match. A search that declares `tracks` must give, through its tracker, the answers
    of `query` along those walks (after `reset`, with k changing, and for a batch). Fitting on a
    metric it does not serve, a NaN query and a k larger than the history raise
    `IODAError`.

    It takes the arguments of [SearchCase][ioda.testing.searches.SearchCase].

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
    """
    case = SearchCase(search, params=params, metrics=metrics, dim=dim, seed=seed,
                      min_recall=min_recall)
    checks = [check_name, check_clone, check_serves_some_metric, check_refuses_unserved_metrics,
              check_fit_returns_self, check_query_shapes_and_order, check_distances_match_metric,
              check_matches_brute_force, check_walks_match_brute_force, check_single_query,
              check_nan_query_refused, check_k_too_large_refused]
    if case.cls.tracks:
        checks.append(check_tracker_matches_query)
    for fn in checks:
        yield named(fn, case)
