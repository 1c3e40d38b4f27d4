"""Public conformance checks for plugins, named and parametrizable like scikit-learn's.

Each rule of the [`Detector`][ioda.core.base.Detector], [`Metric`][ioda.core.base.Metric]
and [`Search`][ioda.core.base.Search] contracts is a named check. The generators
[`detector_checks`][ioda.core.checks.detector_checks],
[`metric_checks`][ioda.core.checks.metric_checks] and
[`search_checks`][ioda.core.checks.search_checks] yield `(name, check)` pairs, where
`check()` raises `AssertionError` naming the broken rule.
[`parametrize_with_checks`][ioda.core.checks.parametrize_with_checks] turns them into
one pytest test per plugin and check, as scikit-learn's does; a third-party package
runs them on its own classes:

```python
from ioda.core.checks import parametrize_with_checks

@parametrize_with_checks([MyDetector, MyMetric(p=3)])
def test_my_plugins(check):
    check()
```

which reports, for instance, `test_my_plugins[MyDetector-check_far_states_flagged]`.
[`check_detector`][ioda.core.checks.check_detector],
[`check_metric`][ioda.core.checks.check_metric] and
[`check_search`][ioda.core.checks.check_search] run all of a plugin's checks at once.

A plugin given as a class is built with its declared `test_params` (fast settings,
fewer epochs say); a plugin given as an instance is checked with its own parameters.
The checks call only the public contract (`fit`, `score`, `predict`, `embed`,
`pairwise`, `distance`, `query`, and the declared abilities), so a plugin that
overrides public methods directly passes them as well as one built on the template.
[`sklearn_checks`][ioda.core.checks.sklearn_checks] adds the applicable subset of
scikit-learn's own estimator checks.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from ioda.core.base import Component, Detector, Metric, Search
from ioda.core.history import History
from ioda.core.plugins import create, get_plugin, registry
from ioda.core.synthetic import far_states, outward_walks, trajectories
from ioda.core.validation import IODAError, NotFittedError

Check = tuple[str, Callable[[], None]]


# -- helpers ----------------------------------------------------------------------------


def _prototype(obj, base: type, params: dict | None) -> Component:
    """An unfitted instance to check: a class with its `test_params`, or the instance given."""
    if isinstance(obj, type):
        if not issubclass(obj, base):
            raise AssertionError(f"{obj.__name__} must subclass ioda.{base.__name__}")
        return obj(**{**obj.test_params, **(params or {})})
    if not isinstance(obj, base):
        raise AssertionError(f"{obj!r} must be an ioda.{base.__name__}")
    return _fresh(obj, params)


def _fresh(proto: Component, params: dict | None = None) -> Any:
    """A new unfitted instance with `proto`'s parameters (what `clone` makes, uncopied)."""
    return type(proto)(**{**proto.get_params(deep=False), **(params or {})})


def _expect_error(exc_types, fn, rule: str) -> None:
    try:
        fn()
    except exc_types:
        return
    except Exception as exc:  # noqa: BLE001 - the wrong exception type is the failure
        raise AssertionError(f"{rule}: raised {type(exc).__name__}: {exc}") from exc
    raise AssertionError(f"{rule}: no error was raised")


def _named(name: str, fn: Callable[[], None]) -> Check:
    @functools.wraps(fn)
    def check() -> None:
        fn()

    check.__name__ = check.__qualname__ = name
    return name, check


def _check_name(cls: type) -> None:
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        raise AssertionError(f"{cls.__name__}.name must be an identifier string, got {name!r}")
    for key in cls.default_params():
        if key.endswith("_"):
            raise AssertionError(f"{cls.__name__} parameter {key!r} must not end in '_'")


def _check_clone(proto: Component) -> None:
    from sklearn.base import clone

    params = proto.get_params(deep=False)
    twin = clone(proto)
    if type(twin) is not type(proto) or twin.get_params(deep=False).keys() != params.keys():
        raise AssertionError("sklearn.base.clone must give an equal unfitted instance")
    if twin.set_params(**params) is not twin:
        raise AssertionError("set_params must return self")
    if sorted(params) != sorted(type(proto).default_params()):
        raise AssertionError(f"get_params() keys {sorted(params)} must be the __init__ "
                             f"parameters {sorted(type(proto).default_params())}")


# -- detectors --------------------------------------------------------------------------


def detector_checks(detector, *, params: dict | None = None, dim: int = 4,
                    seed: int = 0) -> Iterator[Check]:
    """The named checks of the [`Detector`][ioda.core.base.Detector] contract.

    A detector that declares `baseline` (it ignores the state on purpose, as `never`
    and `always` do) is not given `check_far_states_score_higher` and
    `check_far_states_flagged`; it gets every other check.

    Args:
        detector: a detector class (built with its `test_params`) or unfitted instance.
        params: constructor arguments that override those.
        dim: state dimension of the synthetic history.
        seed: seed of the synthetic history and states.

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
        One fitted detector is shared by the checks that only read it.
    """
    proto = _prototype(detector, Detector, params)
    cls = type(proto)
    history = trajectories(600, dim, steps=60, seed=seed)
    X = history.states
    far = far_states(history, 50, seed=seed)

    @functools.cache
    def fitted() -> Detector:
        det = _fresh(proto)
        det.fit(X)
        return det

    @functools.cache
    def scores() -> np.ndarray:
        return np.asarray(fitted().score(X))

    def check_name():
        _check_name(cls)

    def check_clone():
        _check_clone(proto)

    def check_unfitted_score_raises():
        _expect_error(NotFittedError, lambda: _fresh(proto).score(X[:3]),
                      "score before fit must raise ioda.NotFittedError")

    def check_fit_returns_self():
        det = _fresh(proto)
        if det.fit(X) is not det:
            raise AssertionError("fit must return self")

    def check_threshold():
        threshold = getattr(fitted(), "threshold_", None)
        if not isinstance(threshold, float | np.floating) or not np.isfinite(threshold):
            raise AssertionError(f"fit must set threshold_ to a finite float, got {threshold!r}")

    def check_score_shape():
        s = scores()
        if s.shape != (len(X),) or not np.isfinite(s).all():
            raise AssertionError(f"score must return ({len(X)},) finite values, got {s.shape}")

    def check_predict():
        det = fitted()
        flags = np.asarray(det.predict(X))
        if flags.dtype != bool or flags.shape != (len(X),):
            raise AssertionError(f"predict must return ({len(X)},) bool, got {flags.dtype} {flags.shape}")
        if not np.array_equal(flags, scores() > det.threshold_):
            raise AssertionError("predict(X) must be score(X) > threshold_")

    def check_decision_function():
        if not np.allclose(fitted().decision_function(X), scores(), rtol=1e-9, atol=1e-12):
            raise AssertionError("decision_function(X) must equal score(X)")

    def check_single_state():
        single = np.asarray(fitted().score(X[0]))
        if single.shape != (1,) or not np.isclose(single[0], scores()[0], rtol=1e-6, atol=1e-9):
            raise AssertionError("a single (d,) state must score like the first row of a batch")

    def check_scores_one_state_at_a_time():
        # A control step scores one state: a score that depends on the batch (PyOD's ECOD)
        # is not the score the step sees.
        det = fitted()
        Q = np.concatenate([X[::75] + 0.01, far[:4]])
        alone = np.array([np.asarray(det.score(q)).reshape(-1)[0] for q in Q])
        if not np.allclose(np.asarray(det.score(Q)), alone, rtol=1e-6, atol=1e-9):
            raise AssertionError("each state must score alone as it scores in a batch")

    def check_far_states_score_higher():
        s, far_scores = scores(), np.asarray(fitted().score(far))
        if not np.median(far_scores) > np.quantile(s, 0.9):
            raise AssertionError(
                f"states far from D must score above D: median far score {np.median(far_scores):.4g} "
                f"<= 90th percentile on D {np.quantile(s, 0.9):.4g}"
            )

    def check_far_states_flagged():
        share = np.asarray(fitted().predict(far)).mean()
        if not share > 0.9:
            raise AssertionError(f"only {share:.0%} of far states were flagged OOD")

    def check_fit_idempotent():
        again = _fresh(proto).fit(X).score(X)
        if not np.allclose(again, scores(), rtol=1e-5, atol=1e-8):
            raise AssertionError("fitting twice with the same parameters must give the same scores")

    def check_nan_refused():
        bad = X[:3].copy()
        bad[1, 0] = np.nan
        _expect_error(IODAError, lambda: fitted().score(bad), "a NaN state must raise IODAError")

    def check_wrong_dimension_refused():
        _expect_error(IODAError, lambda: fitted().score(X[:3, :-1]),
                      "a wrong state dimension must raise IODAError")

    def check_one_row_history_refused():
        _expect_error(IODAError, lambda: _fresh(proto).fit(X[:1]), "a 1-row history must raise IODAError")

    def check_shared_search_scores_match():
        metric = create("metric", "l1").fit(X)
        search = create("search", "brute").fit(X, metric)
        det = _fresh(proto)
        if det.fit_with_search(X, search) is not det:
            raise AssertionError("fit_with_search must return self")
        k = det.k
        if not isinstance(k, int | np.integer) or not 1 <= k < len(X):
            raise AssertionError(f"a detector that shares a search needs an int k >= 1, got {k!r}")
        if not np.isfinite(det.threshold_):
            raise AssertionError(f"fit_with_search must set a finite threshold_, got {det.threshold_}")
        Q = np.concatenate([X[::50] + 0.01, far[:10]])
        shared = det.score_from_distances(search.query(Q, k)[0])
        if not np.allclose(shared, det.score(Q), rtol=1e-6, atol=1e-9):
            raise AssertionError("score_from_distances(search.query(X, k)[0]) must equal score(X)")

    checks = [check_name, check_clone, check_unfitted_score_raises, check_fit_returns_self,
              check_threshold, check_score_shape, check_predict, check_decision_function,
              check_single_state, check_scores_one_state_at_a_time]
    if not cls.baseline:  # never/always ignore the state on purpose: nothing to rank far states by
        checks += [check_far_states_score_higher, check_far_states_flagged]
    checks += [check_fit_idempotent, check_nan_refused, check_wrong_dimension_refused,
               check_one_row_history_refused]
    if cls.shares_search:
        checks.append(check_shared_search_scores_match)
    for fn in checks:
        yield _named(fn.__name__, fn)


# -- metrics ----------------------------------------------------------------------------


def metric_checks(metric, *, params: dict | None = None, dim: int = 4,
                  seed: int = 0) -> Iterator[Check]:
    """The named checks of the [`Metric`][ioda.core.base.Metric] contract.

    Distances are finite, non-negative, zero on identical states, symmetric and obey
    the triangle inequality; `distance` agrees with `pairwise` and, for an embedding
    metric, with the Lp norm of `embed`; inf and a wrong dimension raise `IODAError`.
    A metric that declares `fits_history` is also checked through `fit_history`.

    Args:
        metric: a metric class (built with its `test_params`) or unfitted instance.
        params: constructor arguments that override those.
        dim: state dimension of the synthetic history.
        seed: seed of the synthetic history and states.

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
    """
    proto = _prototype(metric, Metric, params)
    cls = type(proto)
    history = trajectories(400, dim, steps=40, seed=seed)
    rng = np.random.default_rng(seed)
    A, B, C = (history.states[rng.choice(len(history), 30)] for _ in range(3))

    @functools.cache
    def fitted() -> Metric:
        m = _fresh(proto)
        m.fit(history.states)
        return m

    @functools.cache
    def dab() -> np.ndarray:
        return np.asarray(fitted().distance(A, B))

    def check_name():
        _check_name(cls)

    def check_clone():
        _check_clone(proto)

    def check_fit_returns_self():
        m = _fresh(proto)
        if m.fit(history.states) is not m:
            raise AssertionError("fit must return self")

    def check_distance_finite_non_negative():
        d = dab()
        if d.shape != (30,) or not np.isfinite(d).all() or (d < 0).any():
            raise AssertionError("distance must return (n,) finite non-negative values")

    def check_identity_is_zero():
        if not np.allclose(fitted().distance(A, A), 0.0, atol=1e-9):
            raise AssertionError("the distance from a state to itself must be 0")

    def check_symmetric():
        if not np.allclose(dab(), fitted().distance(B, A), rtol=1e-9, atol=1e-12):
            raise AssertionError("the distance must be symmetric")

    def check_triangle_inequality():
        m = fitted()
        if (dab() > m.distance(A, C) + m.distance(C, B) + 1e-9).any():
            raise AssertionError("the distance must obey the triangle inequality")

    def check_pairwise_matches_distance():
        P = np.asarray(fitted().pairwise(A, B))
        if P.shape != (30, 30) or not np.allclose(np.diag(P), dab(), rtol=1e-9, atol=1e-12):
            raise AssertionError("pairwise(A, B) must be (n, m) with diagonal distance(A, B)")

    def check_embedding_norm():
        m = fitted()
        diff = np.abs(np.asarray(m.embed(A)) - np.asarray(m.embed(B)))
        lp = (diff**m.p).sum(1) ** (1.0 / m.p)
        if not np.allclose(lp, dab(), rtol=1e-9, atol=1e-12):
            raise AssertionError(f"distance must equal the L{m.p} norm of the embedding difference")

    def check_inf_refused():
        bad = A.copy()
        bad[0, 0] = np.inf
        _expect_error(IODAError, lambda: fitted().distance(bad, B), "an inf state must raise IODAError")

    def check_wrong_dimension_refused():
        _expect_error(IODAError, lambda: fitted().pairwise(A[:, :-1], B[:, :-1]),
                      "a wrong state dimension must raise IODAError")

    def check_fit_history():
        m = _fresh(proto)
        if m.fit_history(History(history.states, episode_ids=history.episode_ids)) is not m:
            raise AssertionError("fit_history must return self")
        d = np.asarray(m.distance(A, B))
        if d.shape != (30,) or not np.isfinite(d).all() or not np.allclose(m.distance(A, A), 0.0,
                                                                          atol=1e-9):
            raise AssertionError("a metric fitted by fit_history must give finite distances, "
                                 "0 on identical states")

    checks = [check_name, check_clone, check_fit_returns_self, check_distance_finite_non_negative,
              check_identity_is_zero, check_symmetric, check_triangle_inequality,
              check_pairwise_matches_distance]
    if cls.p is not None:
        checks.append(check_embedding_norm)
    checks += [check_inf_refused, check_wrong_dimension_refused]
    if cls.fits_history:
        checks.append(check_fit_history)
    for fn in checks:
        yield _named(fn.__name__, fn)


# -- searches ---------------------------------------------------------------------------


def search_checks(search, *, params: dict | None = None, metrics: list[str] | None = None,
                  dim: int = 4, seed: int = 0, min_recall: float = 0.9) -> Iterator[Check]:
    """The named checks of the [`Search`][ioda.core.base.Search] contract, against brute force.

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

    Args:
        search: a search class (built with its `test_params`) or unfitted instance.
        params: constructor arguments that override those.
        metrics: names of the metrics to check with (default: every registered one).
        dim: state dimension of the synthetic history.
        seed: seed of the synthetic history and queries.
        min_recall: the recall@1 an approximate search must reach.

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
    """
    proto = _prototype(search, Search, params)
    cls = type(proto)
    history = trajectories(1500, dim, steps=50, seed=seed)
    rng = np.random.default_rng(seed)
    Q = history.states[rng.choice(len(history), 100)] + rng.normal(scale=0.05, size=(100, dim))
    Q = np.concatenate([Q, far_states(history, 20, seed=seed)])
    walks = outward_walks(history, 4, 25, seed=seed)  # control-loop order, next to D to far

    @functools.cache
    def metrics_by_serving() -> tuple[dict[str, Metric], dict[str, Metric]]:
        names = metrics if metrics is not None else list(registry("metric"))
        served, unserved = {}, {}
        for name in names:
            metric = create("metric", name, **get_plugin("metric", name).test_params)
            metric.fit(history.states)
            (served if cls.serves(metric) else unserved)[name] = metric
        return served, unserved

    @functools.cache
    def fitted(name: str) -> tuple[Search, np.ndarray, np.ndarray]:
        s = _fresh(proto)
        s.fit(history.states, metrics_by_serving()[0][name])
        dist, idx = s.query(Q, k=3)
        return s, np.asarray(dist), np.asarray(idx)

    def each_served():
        for name, metric in metrics_by_serving()[0].items():
            yield (name, metric, *fitted(name))

    def check_name():
        _check_name(cls)

    def check_clone():
        _check_clone(proto)

    def check_serves_some_metric():
        if not metrics_by_serving()[0]:
            names = list(metrics_by_serving()[1])
            raise AssertionError(f"search {cls.name!r} serves none of the metrics {names}")

    def check_refuses_unserved_metrics():
        for name, metric in metrics_by_serving()[1].items():
            _expect_error(IODAError, lambda metric=metric: _fresh(proto).fit(history.states, metric),
                          f"fitting on unsupported metric {name!r} must raise IODAError")

    def check_fit_returns_self():
        for name, metric in metrics_by_serving()[0].items():
            s = _fresh(proto)
            if s.fit(history.states, metric) is not s:
                raise AssertionError(f"[{name}] fit must return self")

    def check_query_shapes_and_order():
        for name, _, _, dist, idx in each_served():
            if dist.shape != (len(Q), 3) or idx.shape != (len(Q), 3):
                raise AssertionError(f"[{name}] query(k=3) must return two ({len(Q)}, 3) arrays")
            if (np.diff(dist, axis=1) < -1e-9).any():
                raise AssertionError(f"[{name}] distances must be sorted nearest first")
            if idx.min() < 0 or idx.max() >= len(history):
                raise AssertionError(f"[{name}] indices must index the history")

    def check_distances_match_metric():
        for name, metric, _, dist, idx in each_served():
            recomputed = metric.distance(Q, history.states[idx[:, 0]])
            if not np.allclose(recomputed, dist[:, 0], rtol=1e-4, atol=1e-6):
                raise AssertionError(f"[{name}] returned distances must match the metric")

    def check_matches_brute_force():
        for name, metric, s, dist, _ in each_served():
            truth = create("search", "brute").fit(history.states, metric).query(Q, k=1)[0][:, 0]
            if s.exact:
                if not np.allclose(dist[:, 0], truth, rtol=1e-4, atol=1e-6):
                    worst = np.abs(dist[:, 0] - truth).max()
                    raise AssertionError(f"[{name}] exact search differs from brute force by {worst}")
            else:
                recall = np.isclose(dist[:, 0], truth, rtol=1e-4, atol=1e-6).mean()
                if recall < min_recall:
                    raise AssertionError(f"[{name}] recall@1 {recall:.3f} < {min_recall}")

    def check_walks_match_brute_force():
        # One state at a time along walks out of D: the far states an OOD step projects.
        for name, metric, s, _, _ in each_served():
            flat = walks.reshape(-1, dim)
            truth = create("search", "brute").fit(history.states, metric).query(flat, k=1)[0][:, 0]
            got = np.array([s.query(q, k=1)[0][0, 0] for q in flat])
            hit = np.isclose(got, truth, rtol=1e-4, atol=1e-6)
            if s.exact and not hit.all():
                raise AssertionError(f"[{name}] exact search differs from brute force on walks "
                                     f"out of D by {np.abs(got - truth).max()}")
            if not s.exact and hit.mean() < min_recall:
                raise AssertionError(f"[{name}] recall@1 on walks out of D {hit.mean():.3f} "
                                     f"< {min_recall}")

    def check_tracker_matches_query():
        for name, _, s, _, _ in each_served():
            tracker = s.tracker()
            for walk in walks:
                tracker.reset()
                for step, q in enumerate(walk):
                    k = 1 + step % 3
                    got, want = tracker.query(q[None], k), s.query(q[None], k)
                    if not (np.array_equal(got[1], want[1]) and np.allclose(got[0], want[0],
                                                                            rtol=1e-12, atol=0)):
                        raise AssertionError(f"[{name}] the tracker's answer at step {step} of a "
                                             "walk differs from query's")
            got, want = tracker.query(Q, 2), s.query(Q, 2)
            if not (np.array_equal(got[1], want[1]) and np.allclose(got[0], want[0])):
                raise AssertionError(f"[{name}] the tracker's answer to a batch differs from query's")

    def check_single_query():
        for name, _, s, dist, _ in each_served():
            single = s.query(Q[0], k=1)
            if np.shape(single[0]) != (1, 1) or not np.isclose(single[0][0, 0], dist[0, 0], rtol=1e-5):
                raise AssertionError(f"[{name}] a single (d,) query must behave as a batch of one")

    def check_nan_query_refused():
        bad = Q[:2].copy()
        bad[0, 1] = np.nan
        for name, _, s, _, _ in each_served():
            _expect_error(IODAError, lambda s=s: s.query(bad), f"[{name}] a NaN query must raise IODAError")

    def check_k_too_large_refused():
        for name, _, s, _, _ in each_served():
            _expect_error(IODAError, lambda s=s: s.query(Q[:1], k=len(history) + 1),
                          f"[{name}] k larger than the history must raise IODAError")

    checks = [check_name, check_clone, check_serves_some_metric, check_refuses_unserved_metrics,
              check_fit_returns_self, check_query_shapes_and_order, check_distances_match_metric,
              check_matches_brute_force, check_walks_match_brute_force, check_single_query,
              check_nan_query_refused, check_k_too_large_refused]
    if cls.tracks:
        checks.append(check_tracker_matches_query)
    for fn in checks:
        yield _named(fn.__name__, fn)


# -- scikit-learn's checks ---------------------------------------------------------------

# Applicable to every plugin: construction and parameters.
_SKLEARN_PARAMS_CHECKS = (
    "check_no_attributes_set_in_init",
    "check_parameters_default_constructible",
    "check_get_params_invariance",
    "check_set_params",
    "check_estimator_cloneable",
    "check_estimator_repr",
    "check_do_not_raise_errors_in_init_or_set_params",
)
# Applicable where `fit(X, y=None)` is the signature (detectors, metrics).
_SKLEARN_FIT_CHECKS = (
    "check_estimators_fit_returns_self",
    "check_estimators_overwrite_params",
    "check_dont_overwrite_parameters",
    "check_fit_check_is_fitted",
    "check_estimators_unfitted",
    "check_estimators_nan_inf",
    "check_estimators_empty_data_messages",
    "check_estimators_dtypes",
    "check_estimator_sparse_tag",
    "check_estimator_sparse_array",
    "check_estimator_sparse_matrix",
    "check_fit2d_1feature",
    "check_estimators_pickle",
    "check_readonly_memmap_input",
    "check_f_contiguous_array_estimator",
)
# Applicable to detectors, whose `predict` and `decision_function` score states.
_SKLEARN_DETECTOR_CHECKS = (
    "check_fit_idempotent",
    "check_dict_unchanged",
    "check_methods_subset_invariance",
    "check_methods_sample_order_invariance",
)


def sklearn_checks(plugin, *, params: dict | None = None) -> Iterator[Check]:
    """The applicable subset of scikit-learn's estimator checks, as named checks.

    Every plugin gets the checks of construction and parameters (`__init__` only
    stores its arguments, `get_params`/`set_params`/`clone`/`repr` work). Detectors
    and metrics, whose `fit(X, y=None)` follows scikit-learn's signature, also get the
    checks that fitting returns `self`, sets only `_`-suffixed attributes and leaves
    parameters alone, refuses NaN/inf, empty and sparse input, handles dtypes,
    read-only and Fortran-ordered arrays, and pickles. Detectors get the checks that
    `predict`/`decision_function` do not depend on how states are batched or ordered,
    do not change the detector, and give the same result after a second `fit`.

    Left out, because they test a convention ioda's contract replaces:

    - `check_fit_score_takes_y`, `check_pipeline_consistency`: scikit-learn's
      `score(X, y)` is a goodness of fit; a detector's `score(X)` is each state's
      unfamiliarity.
    - `check_fit2d_predict1d`, `check_fit1d`: ioda takes a `(d,)` array as one state.
    - `check_n_features_in`, `check_n_features_in_after_fitting`: ioda records the
      state dimension as `dim_`.
    - `check_dtype_object`: ioda refuses object arrays rather than coercing them.
    - `check_complex_data`, `check_fit2d_1sample`: they match scikit-learn's wording
      of an error ioda raises in its own words.
    - `check_array_api_input` and the classifier, regressor, transformer, clusterer
      and outlier-detector checks: other estimator types (scikit-learn's outlier
      detectors predict -1/+1; ioda's predict True for out of distribution).

    Searches, whose `fit(states, metric)` takes a metric where scikit-learn passes `y`,
    get only the checks of construction and parameters.

    Args:
        plugin: a plugin class (built with its `test_params`) or unfitted instance.
        params: constructor arguments that override those.

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
    """
    from sklearn.utils import estimator_checks

    base = _base_of(plugin)
    proto = _prototype(plugin, base, params)
    names = _SKLEARN_PARAMS_CHECKS
    if base is not Search:
        names += _SKLEARN_FIT_CHECKS
    if base is Detector:
        names += _SKLEARN_DETECTOR_CHECKS
    label = type(proto).__name__
    for name in names:
        sk_check = getattr(estimator_checks, name)
        yield _named(name, functools.partial(sk_check, label, proto))


# -- running and parametrizing ------------------------------------------------------------

_GENERATORS: dict[type, Callable[..., Iterator[Check]]] = {
    Detector: detector_checks,
    Metric: metric_checks,
    Search: search_checks,
}


def _base_of(plugin) -> type:
    cls = plugin if isinstance(plugin, type) else type(plugin)
    for base in _GENERATORS:
        if isinstance(cls, type) and issubclass(cls, base):
            return base
    raise TypeError(f"{plugin!r} is not an ioda Detector, Metric or Search")


def plugin_checks(plugin, **options) -> Iterator[Check]:
    """The named checks of whichever contract `plugin` (a class or instance) implements.

    `options` go to [`detector_checks`][ioda.core.checks.detector_checks],
    [`metric_checks`][ioda.core.checks.metric_checks] or
    [`search_checks`][ioda.core.checks.search_checks].
    """
    return _GENERATORS[_base_of(plugin)](plugin, **options)


def _run_all(checks: Iterable[Check]) -> None:
    for name, check in checks:
        try:
            check()
        except AssertionError as exc:
            raise AssertionError(f"{name}: {exc}") from exc


def check_detector(detector, *, params: dict | None = None, dim: int = 4, seed: int = 0) -> None:
    """Run every check of [`detector_checks`][ioda.core.checks.detector_checks]; raise the first failure."""
    _run_all(detector_checks(detector, params=params, dim=dim, seed=seed))


def check_metric(metric, *, params: dict | None = None, dim: int = 4, seed: int = 0) -> None:
    """Run every check of [`metric_checks`][ioda.core.checks.metric_checks]; raise on the first failure."""
    _run_all(metric_checks(metric, params=params, dim=dim, seed=seed))


def check_search(search, *, params: dict | None = None, metrics: list[str] | None = None,
                 dim: int = 4, seed: int = 0, min_recall: float = 0.9) -> None:
    """Run every check of [`search_checks`][ioda.core.checks.search_checks]; raise on the first failure."""
    _run_all(search_checks(search, params=params, metrics=metrics, dim=dim, seed=seed,
                           min_recall=min_recall))


def _plugin_id(plugin) -> str:
    if isinstance(plugin, type):
        return plugin.__name__
    return "".join(repr(plugin).split())  # scikit-learn's repr lists non-default params


def parametrize_with_checks(plugins: Iterable, *, sklearn: bool = False, **options):
    """A pytest decorator: one test per plugin and named check, with id `Plugin-check_name`.

    The decorated test takes one argument, `check`, and calls it. pytest is imported
    only here, so ioda does not depend on it.

    Args:
        plugins: detector, metric and search classes (built with their `test_params`)
            or unfitted instances, mixed freely.
        sklearn: also run [`sklearn_checks`][ioda.core.checks.sklearn_checks].
        **options: passed to each plugin's check generator (e.g. `dim`, `seed`; for
            searches `metrics`, `min_recall`).

    Example:
        >>> from ioda.plugins.detectors.iforest import IForest
        >>> from ioda.plugins.metrics.lp import L1
        >>> mark = parametrize_with_checks([IForest, L1(axes=[0, 1])])
        >>> ids = [p.id for p in mark.args[1]]
        >>> ids[0], ids[1]
        ('IForest-check_name', 'IForest-check_clone')
    """
    import pytest

    cases = []
    for plugin in plugins:
        label = _plugin_id(plugin)
        checks = list(plugin_checks(plugin, **options))
        if sklearn:
            checks += list(sklearn_checks(plugin, params=options.get("params")))
        cases += [pytest.param(check, id=f"{label}-{name}") for name, check in checks]
    return pytest.mark.parametrize("check", cases)
