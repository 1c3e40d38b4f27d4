"""Public conformance checks for plugins, in the spirit of scikit-learn's ``check_estimator``.

ioda's own tests run them over every registered plugin; a third-party package runs them
on its own classes::

    from ioda.core.checks import check_detector

    def test_my_detector():
        check_detector(MyDetector)

Each check raises :class:`AssertionError` naming the broken rule.
"""

from __future__ import annotations

import numpy as np

from ioda.core.base import Detector, Metric, Search
from ioda.core.plugins import create, registry
from ioda.core.synthetic import far_states, trajectories
from ioda.core.validation import IODAError, NotFittedError


def _instance(obj, base: type, params: dict | None):
    if isinstance(obj, type):
        if not issubclass(obj, base):
            raise AssertionError(f"{obj.__name__} must subclass ioda.{base.__name__}")
        return obj(**(params or {}))
    if not isinstance(obj, base):
        raise AssertionError(f"{obj!r} must be an ioda.{base.__name__}")
    return obj


def _expect_error(exc_types, fn, rule: str) -> None:
    try:
        fn()
    except exc_types:
        return
    except Exception as exc:  # noqa: BLE001 - the wrong exception type is the failure
        raise AssertionError(f"{rule}: raised {type(exc).__name__}: {exc}") from exc
    raise AssertionError(f"{rule}: no error was raised")


def _check_name(cls: type) -> None:
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name.isidentifier():
        raise AssertionError(f"{cls.__name__}.name must be an identifier string, got {name!r}")
    for key in cls.default_params():
        if key.endswith("_"):
            raise AssertionError(f"{cls.__name__} parameter {key!r} must not end in '_'")


def check_detector(detector, *, params: dict | None = None, dim: int = 4, seed: int = 0) -> None:
    """Check a detector class (or unfitted instance) against the :class:`Detector` contract.

    Checks: ``name``; ``fit`` returns ``self`` and sets ``threshold_``; ``score`` is
    ``(n,)`` finite and ``predict`` ``(n,)`` bool; a single ``(d,)`` state is a batch of
    one; states far from D score above D's states; refitting gives the same scores;
    unfitted use, NaN, wrong dimension and a 1-row D raise clear errors.
    """
    det = _instance(detector, Detector, params)
    _check_name(type(det))
    history = trajectories(600, dim, steps=60, seed=seed)
    X = history.states
    _expect_error(NotFittedError, lambda: det.score(X[:3]), "score before fit must raise NotFittedError")
    if det.fit(X) is not det:
        raise AssertionError("fit must return self")
    if not np.isfinite(det.threshold_):
        raise AssertionError(f"threshold_ must be finite, got {det.threshold_}")
    scores = det.score(X)
    if scores.shape != (len(X),) or not np.isfinite(scores).all():
        raise AssertionError(f"score must return ({len(X)},) finite values, got {scores.shape}")
    flags = det.predict(X)
    if flags.dtype != bool or flags.shape != (len(X),):
        raise AssertionError(f"predict must return ({len(X)},) bool, got {flags.dtype} {flags.shape}")
    if not np.isclose(det.score(X[0])[0], scores[0], rtol=1e-6, atol=1e-9):
        raise AssertionError("a single (d,) state must score like the first row of a batch")
    far = far_states(history, 50, seed=seed)
    far_scores = det.score(far)
    if not np.median(far_scores) > np.quantile(scores, 0.9):
        raise AssertionError(
            f"states far from D must score above D: median far score {np.median(far_scores):.4g} "
            f"<= 90th percentile on D {np.quantile(scores, 0.9):.4g}"
        )
    if not det.predict(far).mean() > 0.9:
        raise AssertionError(f"only {det.predict(far).mean():.0%} of far states were flagged OOD")
    again = _instance(type(det), Detector, det.get_params()).fit(X).score(X)
    if not np.allclose(again, scores, rtol=1e-5, atol=1e-8):
        raise AssertionError("fitting twice with the same parameters must give the same scores")
    bad = X[:3].copy()
    bad[1, 0] = np.nan
    _expect_error(IODAError, lambda: det.score(bad), "a NaN state must raise IODAError")
    _expect_error(IODAError, lambda: det.score(X[:3, :-1]), "a wrong state dimension must raise IODAError")
    fresh = _instance(type(det), Detector, det.get_params())
    _expect_error(IODAError, lambda: fresh.fit(X[:1]), "a 1-row history must raise IODAError")


def check_metric(metric, *, params: dict | None = None, dim: int = 4, seed: int = 0) -> None:
    """Check a metric class (or instance) against the :class:`Metric` contract.

    Checks: ``fit`` returns ``self``; distances are finite, non-negative, zero on
    identical states, symmetric and obey the triangle inequality; ``distance`` agrees
    with ``pairwise`` and, for embedding metrics, with the Lp norm of the embedding;
    NaN and a wrong dimension raise clear errors.
    """
    m = _instance(metric, Metric, params)
    _check_name(type(m))
    history = trajectories(400, dim, steps=40, seed=seed)
    if m.fit(history.states) is not m:
        raise AssertionError("fit must return self")
    rng = np.random.default_rng(seed)
    A, B, C = (history.states[rng.choice(len(history), 30)] for _ in range(3))
    dab, dba = m.distance(A, B), m.distance(B, A)
    if dab.shape != (30,) or not np.isfinite(dab).all() or (dab < 0).any():
        raise AssertionError("distance must return (n,) finite non-negative values")
    if not np.allclose(m.distance(A, A), 0.0, atol=1e-9):
        raise AssertionError("the distance from a state to itself must be 0")
    if not np.allclose(dab, dba, rtol=1e-9, atol=1e-12):
        raise AssertionError("the distance must be symmetric")
    if (dab > m.distance(A, C) + m.distance(C, B) + 1e-9).any():
        raise AssertionError("the distance must obey the triangle inequality")
    P = m.pairwise(A, B)
    if P.shape != (30, 30) or not np.allclose(np.diag(P), dab, rtol=1e-9, atol=1e-12):
        raise AssertionError("pairwise(A, B) must be (n, m) with diagonal distance(A, B)")
    if m.p is not None:
        diff = np.abs(m.embed(A) - m.embed(B))
        lp = (diff**m.p).sum(1) ** (1.0 / m.p)
        if not np.allclose(lp, dab, rtol=1e-9, atol=1e-12):
            raise AssertionError(f"distance must equal the L{m.p} norm of the embedding difference")
    bad = A.copy()
    bad[0, 0] = np.inf
    _expect_error(IODAError, lambda: m.distance(bad, B), "an inf state must raise IODAError")
    _expect_error(IODAError, lambda: m.pairwise(A[:, :-1], B[:, :-1]),
                  "a wrong state dimension must raise IODAError")


def check_search(search, *, params: dict | None = None, metrics: list[str] | None = None,
                 dim: int = 4, seed: int = 0, min_recall: float = 0.9) -> None:
    """Check a search class (or instance) against brute force, for every metric it serves.

    For each registered metric (or ``metrics``) the search declares it can serve, the
    nearest distances of an exact search must equal brute force's; an approximate one
    must reach ``min_recall`` at k=1. Always: ``(n, k)`` outputs sorted nearest first,
    valid indices whose recomputed distances match, and a clear error for a metric the
    search cannot serve, for NaN queries and for a k larger than the history.
    """
    proto = _instance(search, Search, params)
    cls = type(proto)
    _check_name(cls)
    history = trajectories(1500, dim, steps=50, seed=seed)
    rng = np.random.default_rng(seed)
    Q = history.states[rng.choice(len(history), 100)] + rng.normal(scale=0.05, size=(100, dim))
    Q = np.concatenate([Q, far_states(history, 20, seed=seed)])
    names = metrics if metrics is not None else list(registry("metric"))
    served = 0
    for metric_name in names:
        metric = create("metric", metric_name).fit(history.states)
        s = _instance(cls, Search, proto.get_params())
        if cls.supported_p is not None and metric.p not in cls.supported_p:
            _expect_error(IODAError, lambda s=s, metric=metric: s.fit(history.states, metric),
                          f"fitting on unsupported metric {metric_name!r} must raise IODAError")
            continue
        served += 1
        if s.fit(history.states, metric) is not s:
            raise AssertionError("fit must return self")
        dist, idx = s.query(Q, k=3)
        if dist.shape != (len(Q), 3) or idx.shape != (len(Q), 3):
            raise AssertionError(f"query(k=3) must return two ({len(Q)}, 3) arrays")
        if (np.diff(dist, axis=1) < -1e-9).any():
            raise AssertionError("distances must be sorted nearest first")
        if idx.min() < 0 or idx.max() >= len(history):
            raise AssertionError("indices must index the history")
        recomputed = metric.distance(Q, history.states[idx[:, 0]])
        if not np.allclose(recomputed, dist[:, 0], rtol=1e-4, atol=1e-6):
            raise AssertionError(f"[{metric_name}] returned distances must match the metric")
        truth = create("search", "brute").fit(history.states, metric).query(Q, k=1)[0][:, 0]
        if s.exact:
            if not np.allclose(dist[:, 0], truth, rtol=1e-4, atol=1e-6):
                worst = np.abs(dist[:, 0] - truth).max()
                raise AssertionError(f"[{metric_name}] exact search differs from brute force by {worst}")
        else:
            recall = np.isclose(dist[:, 0], truth, rtol=1e-4, atol=1e-6).mean()
            if recall < min_recall:
                raise AssertionError(f"[{metric_name}] recall@1 {recall:.3f} < {min_recall}")
        single = s.query(Q[0], k=1)
        if single[0].shape != (1, 1) or not np.isclose(single[0][0, 0], dist[0, 0], rtol=1e-5):
            raise AssertionError("a single (d,) query must behave as a batch of one")
        bad = Q[:2].copy()
        bad[0, 1] = np.nan
        _expect_error(IODAError, lambda s=s, bad=bad: s.query(bad), "a NaN query must raise IODAError")
        _expect_error(IODAError, lambda s=s: s.query(Q[:1], k=len(history) + 1),
                      "k larger than the history must raise IODAError")
    if served == 0:
        raise AssertionError(f"search {cls.name!r} serves none of the metrics {names}")
