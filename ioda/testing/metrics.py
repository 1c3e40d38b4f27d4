"""The checks of the [`Metric`][ioda.core.base.Metric] contract, one function per rule.

[metric_checks][ioda.testing.metrics.metric_checks] yields the ones that apply, on one
[MetricCase][ioda.testing.metrics.MetricCase]; [ioda.testing][] says what each takes.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator

import numpy as np

from ioda.core.base import Metric
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.synthetic import trajectories
from ioda.testing.common import Check, PluginCase, case_of, check_clone, check_name, expect_error, named


class MetricCase(PluginCase):
    """A metric to check, with a synthetic history and three sets of 30 of its states ``A, B, C``.

    The metric and `params` are taken as by [PluginCase][ioda.testing.common.PluginCase];
    `dim` and `seed` set the history's state dimension and seed.
    """

    base = Metric

    def __init__(self, metric, *, params: dict | None = None, dim: int = 4, seed: int = 0):
        super().__init__(metric, params)
        self.history = trajectories(400, dim, steps=40, seed=seed)
        rng = np.random.default_rng(seed)
        self.A, self.B, self.C = (self.history.states[rng.choice(len(self.history), 30)]
                                  for _ in range(3))

    @functools.cached_property
    def fitted(self) -> Metric:
        """The metric fitted on the history's states (shared by the checks that only read it)."""
        m = self.fresh()
        m.fit(self.history.states)
        return m

    @functools.cached_property
    def dab(self) -> np.ndarray:
        """``distance(A, B)`` of the fitted metric."""
        return np.asarray(self.fitted.distance(self.A, self.B))


def _case(metric, options) -> MetricCase:
    return case_of(metric, MetricCase, options)


def check_fit_returns_self(metric, **options) -> None:
    """``fit`` returns the metric."""
    case = _case(metric, options)
    m = case.fresh()
    if m.fit(case.history.states) is not m:
        raise AssertionError("fit must return self")


def check_distance_finite_non_negative(metric, **options) -> None:
    """``distance`` gives one finite, non-negative value per pair."""
    d = _case(metric, options).dab
    if d.shape != (30,) or not np.isfinite(d).all() or (d < 0).any():
        raise AssertionError("distance must return (n,) finite non-negative values")


def check_identity_is_zero(metric, **options) -> None:
    """The distance from a state to itself is 0."""
    case = _case(metric, options)
    if not np.allclose(case.fitted.distance(case.A, case.A), 0.0, atol=1e-9):
        raise AssertionError("the distance from a state to itself must be 0")


def check_symmetric(metric, **options) -> None:
    """``distance(A, B)`` equals ``distance(B, A)``."""
    case = _case(metric, options)
    if not np.allclose(case.dab, case.fitted.distance(case.B, case.A), rtol=1e-9, atol=1e-12):
        raise AssertionError("the distance must be symmetric")


def check_triangle_inequality(metric, **options) -> None:
    """``d(A, B) <= d(A, C) + d(C, B)``."""
    case = _case(metric, options)
    m = case.fitted
    if (case.dab > m.distance(case.A, case.C) + m.distance(case.C, case.B) + 1e-9).any():
        raise AssertionError("the distance must obey the triangle inequality")


def check_pairwise_matches_distance(metric, **options) -> None:
    """``pairwise(A, B)`` is ``(n, m)`` with ``distance(A, B)`` on its diagonal."""
    case = _case(metric, options)
    P = np.asarray(case.fitted.pairwise(case.A, case.B))
    if P.shape != (30, 30) or not np.allclose(np.diag(P), case.dab, rtol=1e-9, atol=1e-12):
        raise AssertionError("pairwise(A, B) must be (n, m) with diagonal distance(A, B)")


def check_embedding_norm(metric, **options) -> None:
    """An embedding metric's distance is the Lp norm of the embeddings' difference."""
    case = _case(metric, options)
    m = case.fitted
    diff = np.abs(np.asarray(m.embed(case.A)) - np.asarray(m.embed(case.B)))
    lp = (diff**m.p).sum(1) ** (1.0 / m.p)
    if not np.allclose(lp, case.dab, rtol=1e-9, atol=1e-12):
        raise AssertionError(f"distance must equal the L{m.p} norm of the embedding difference")


def check_inf_refused(metric, **options) -> None:
    """An inf state raises [ioda.IODAError][]."""
    case = _case(metric, options)
    bad = case.A.copy()
    bad[0, 0] = np.inf
    expect_error(IODAError, lambda: case.fitted.distance(bad, case.B), "an inf state must raise IODAError")


def check_wrong_dimension_refused(metric, **options) -> None:
    """States of another dimension than D's raise [ioda.IODAError][]."""
    case = _case(metric, options)
    expect_error(IODAError, lambda: case.fitted.pairwise(case.A[:, :-1], case.B[:, :-1]),
                 "a wrong state dimension must raise IODAError")


def check_fit_history(metric, **options) -> None:
    """A metric declaring ``fits_history``: ``fit_history`` returns it and its distances behave."""
    case = _case(metric, options)
    history = case.history
    m = case.fresh()
    if m.fit_history(History(history.states, episode_ids=history.episode_ids)) is not m:
        raise AssertionError("fit_history must return self")
    d = np.asarray(m.distance(case.A, case.B))
    if d.shape != (30,) or not np.isfinite(d).all() or not np.allclose(m.distance(case.A, case.A), 0.0,
                                                                      atol=1e-9):
        raise AssertionError("a metric fitted by fit_history must give finite distances, "
                             "0 on identical states")


def metric_checks(metric, *, params: dict | None = None, dim: int = 4,
                  seed: int = 0) -> Iterator[Check]:
    """The named checks of the [`Metric`][ioda.core.base.Metric] contract that apply.

    Distances are finite, non-negative, zero on identical states, symmetric and obey
    the triangle inequality; `distance` agrees with `pairwise` and, for an embedding
    metric, with the Lp norm of `embed`; inf and a wrong dimension raise `IODAError`.
    A metric that declares `fits_history` is also checked through `fit_history`.

    It takes the arguments of [MetricCase][ioda.testing.metrics.MetricCase].

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
    """
    case = MetricCase(metric, params=params, dim=dim, seed=seed)
    checks = [check_name, check_clone, check_fit_returns_self, check_distance_finite_non_negative,
              check_identity_is_zero, check_symmetric, check_triangle_inequality,
              check_pairwise_matches_distance]
    if case.cls.p is not None:
        checks.append(check_embedding_norm)
    checks += [check_inf_refused, check_wrong_dimension_refused]
    if case.cls.fits_history:
        checks.append(check_fit_history)
    for fn in checks:
        yield named(fn, case)
