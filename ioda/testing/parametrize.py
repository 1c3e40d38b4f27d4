"""Running a plugin's or a task's checks: all at once, or one pytest test per check."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any

from ioda.core.base import Detector, Metric, Search
from ioda.core.task import Task
from ioda.testing.common import Check, run_all
from ioda.testing.detectors import detector_checks
from ioda.testing.estimators import sklearn_checks
from ioda.testing.metrics import metric_checks
from ioda.testing.searches import search_checks
from ioda.testing.tasks import task_checks

_GENERATORS: dict[type, Callable[..., Iterator[Check]]] = {
    Detector: detector_checks,
    Metric: metric_checks,
    Search: search_checks,
    Task: task_checks,
}


def _contract_of(obj) -> type:
    cls = obj if isinstance(obj, type) else type(obj)
    for base in _GENERATORS:
        if issubclass(cls, base):
            return base
    raise TypeError(f"{obj!r} is not an ioda Detector, Metric, Search or Task")


def plugin_checks(plugin, **options) -> Iterator[Check]:
    """The named checks of whichever contract `plugin` (a class or instance) implements.

    `options` go to [`detector_checks`][ioda.testing.detectors.detector_checks],
    [`metric_checks`][ioda.testing.metrics.metric_checks],
    [`search_checks`][ioda.testing.searches.search_checks] or
    [`task_checks`][ioda.testing.tasks.task_checks].
    """
    return _GENERATORS[_contract_of(plugin)](plugin, **options)


def check_detector(detector, *, params: dict | None = None, dim: int = 4, seed: int = 0) -> None:
    """Run every check of [`detector_checks`][ioda.testing.detectors.detector_checks]; raise the first."""
    run_all(detector_checks(detector, params=params, dim=dim, seed=seed))


def check_metric(metric, *, params: dict | None = None, dim: int = 4, seed: int = 0) -> None:
    """Run every check of [`metric_checks`][ioda.testing.metrics.metric_checks]; raise the first."""
    run_all(metric_checks(metric, params=params, dim=dim, seed=seed))


def check_search(search, *, params: dict | None = None, metrics: list[str] | None = None,
                 dim: int = 4, seed: int = 0, min_recall: float = 0.9) -> None:
    """Run every check of [`search_checks`][ioda.testing.searches.search_checks]; raise the first."""
    run_all(search_checks(search, params=params, metrics=metrics, dim=dim, seed=seed,
                          min_recall=min_recall))


def check_task(task, *, overrides: dict[str, Any] | None = None, seed: int = 0,
               volatile: Iterable[str] = ()) -> None:
    """Run every check of [`task_checks`][ioda.testing.tasks.task_checks]; raise the first failure.

    Args:
        task: a [Task][ioda.Task] subclass or instance.
        overrides: ``task.yaml`` keys to change for speed, e.g. ``{"max_steps": 30}``.
        seed: the seed of the checked trial.
        volatile: result columns that measure time, left out of the determinism check.

    Raises:
        AssertionError: ``check_<rule>: <what is wrong>`` for the first rule broken.
    """
    run_all(task_checks(task, overrides=overrides, seed=seed, volatile=volatile))


def _plugin_id(plugin) -> str:
    if isinstance(plugin, type):
        return plugin.__name__
    return "".join(repr(plugin).split())  # scikit-learn's repr lists non-default params


def parametrize_with_checks(plugins: Iterable, *, sklearn: bool = False, **options):
    """A pytest decorator: one test per plugin and named check, with id `Plugin-check_name`.

    The decorated test takes one argument, `check`, and calls it. pytest is imported
    only here, so ioda does not depend on it.

    Args:
        plugins: detector, metric, search and task classes (plugins built with their
            `test_params`) or unfitted instances, mixed freely.
        sklearn: also run [`sklearn_checks`][ioda.testing.estimators.sklearn_checks]
            (on detectors, metrics and searches).
        **options: passed to each one's check generator (e.g. `dim`, `seed`; for
            searches `metrics`, `min_recall`; for tasks `overrides`, `volatile`).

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
        if sklearn and _contract_of(plugin) is not Task:
            checks += list(sklearn_checks(plugin, params=options.get("params")))
        cases += [pytest.param(check, id=f"{label}-{name}") for name, check in checks]
    return pytest.mark.parametrize("check", cases)
