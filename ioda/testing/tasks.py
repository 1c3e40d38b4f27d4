"""The checks of the [`Task`][ioda.Task] contract, one function per rule, run on the task itself.

A task package runs them in its own tests, as scikit-learn's ``check_estimator`` and
Gymnasium's ``check_env`` are run:

```python
from ioda.testing import check_task

def test_my_task_meets_the_contract():
    check_task(MyTask, overrides={"max_steps": 30})
```

Each ``check_*`` takes a task class or instance, or a [TaskCase][ioda.testing.tasks.TaskCase]
(which sets the task up once and shares its episodes between checks), and raises
`AssertionError` naming the broken rule. The task's config node is its ``task.yaml`` as
``ioda-bench`` types it, with ``overrides``; the user is its ``default_user``; the episodes
run under the ``rl`` condition (no detector to fit), in the loop every run uses.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import functools
import math
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ioda.bench.configs import check_task_keys, task_schema, user_partial
from ioda.core.detection import ORACLE_PREFIX
from ioda.core.episode import Episode, User
from ioda.core.history import History
from ioda.core.partition import Partition
from ioda.core.task import Task, TaskSetup, Trial, contract_problems
from ioda.core.validation import check_int
from ioda.core.wrapper import PartitionedControl
from ioda.testing.common import Check, case_of, expect_valid, named

SCALAR_TYPES = (bool, int, float, str, np.bool_, np.integer, np.floating)


class TaskCase:
    """A task to check: its config node and user, set up once, and its first trial run twice.

    Args:
        task: a [Task][ioda.Task] subclass or instance.
        overrides: ``task.yaml`` keys to change (fewer steps or a smaller scene keeps the
            check fast), e.g. ``{"max_steps": 30}``.
        seed: the run's seed; the trial is episode 0 under it, as in ``ioda-bench``.
        volatile: result columns that measure time (CPU or wall seconds), so differ
            between identical runs; the determinism check leaves them out.
    """

    def __init__(self, task, *, overrides: dict[str, Any] | None = None, seed: int = 0,
                 volatile: Iterable[str] = ()):
        self.cls = task if isinstance(task, type) else type(task)
        if not (isinstance(self.cls, type) and issubclass(self.cls, Task)):
            raise AssertionError(f"{task!r} must be an ioda.Task subclass or instance")
        self.task = task() if isinstance(task, type) else task
        self.overrides, self.seed, self.volatile = dict(overrides or {}), seed, tuple(volatile)

    @functools.cached_property
    def node(self) -> DictConfig:
        """The task's config node: ``task.yaml`` typed as ``ioda-bench`` types it, with the overrides."""
        node = task_schema(self.cls.name, self.cls.conf_dir)
        for key, value in self.overrides.items():
            node[key] = value
        check_task_keys(node, self.cls)
        return node

    @functools.cached_property
    def make_user(self) -> Callable[..., User]:
        """The task's default user, as ``ioda-bench`` builds it (a partial of its class)."""
        path = Path(self.cls.conf_dir) / "user" / f"{self.cls.default_user}.yaml"
        return user_partial(OmegaConf.to_container(OmegaConf.load(path), resolve=True))

    @functools.cached_property
    def setup(self) -> TaskSetup:
        """The task's setup of ``node``."""
        return self.task.setup(self.node)

    def run(self) -> tuple[Trial, Episode, dict[str, Any]]:
        """Episode 0 under ``seed`` and the ``rl`` condition: its trial, record and results."""
        setup = self.setup
        rng = np.random.default_rng([self.seed, 0])
        trial = self.task.trial(setup, self.make_user, rng, seed=self.seed, episode=0)
        record = trial.run(PartitionedControl(setup.env, setup.controller("rl")), setup.max_steps,
                           setup.expectation)
        return trial, record, self.task.results(setup, trial, record)

    @functools.cached_property
    def first(self) -> tuple[Trial, Episode, dict[str, Any]]:
        """The first run of episode 0 (shared by the checks that only read it)."""
        return self.run()


def _case(task, options) -> TaskCase:
    return case_of(task, TaskCase, options)


def check_class_attributes(task, **options) -> None:
    """The class has the contract's attributes with their types, its methods, and its config folder.

    The same rules the registry applies when it loads a task
    ([contract_problems][ioda.core.task.contract_problems]).
    """
    case = _case(task, options)
    problems = contract_problems(case.cls)
    if problems:
        raise AssertionError(f"{case.cls.__name__}: " + "; ".join(problems))


def check_config_folder(task, **options) -> None:
    """``conf_dir``: ``task.yaml`` composes as a typed node; every user, preset and protocol is a mapping."""
    case = _case(task, options)
    case.node  # noqa: B018 - builds the typed node: a default of an unsupported kind fails here
    conf = Path(case.cls.conf_dir)
    for path in sorted((conf / "user").glob("*.yaml")):
        node = OmegaConf.load(path)
        if not isinstance(node, DictConfig) or "_target_" not in node:
            raise AssertionError(f"{path} must be a mapping with a _target_ (the user's class)")
    for group in ("experiment", "study"):
        for path in sorted((conf / group).glob("*.yaml")):
            if not isinstance(OmegaConf.load(path), DictConfig):
                raise AssertionError(f"{path} must hold a mapping")


def check_setup(task, **options) -> None:
    """``setup`` returns a [TaskSetup][ioda.TaskSetup] whose parts fit together.

    The history's states have the env's observation dimension, the policy maps the
    reset's observation to a finite full action, ``max_steps`` is a positive integer, and
    ``failure`` and ``expectation`` are a predicate and a [UserExpectation][ioda.UserExpectation]
    or anything with its ``deviation`` (or None).
    """
    case = _case(task, options)
    setup = case.setup
    if not isinstance(setup, TaskSetup):
        raise AssertionError(f"setup must return an ioda.TaskSetup, got {type(setup).__name__}")
    if not isinstance(setup.history, History) or not isinstance(setup.partition, Partition):
        raise AssertionError("setup's history must be an ioda.History and its partition an ioda.Partition")
    expect_valid(check_int, "setup's max_steps", setup.max_steps, low=1)
    if setup.failure is not None and not callable(setup.failure):
        raise AssertionError("setup's failure must be an obs -> bool callable or None")
    if setup.expectation is not None and not callable(getattr(setup.expectation, "deviation", None)):
        raise AssertionError("setup's expectation must be an ioda.UserExpectation (with deviation(s, u, "
                             "s')) or None")
    obs, _ = setup.env.reset(seed=case.seed)
    obs = np.asarray(obs)
    if obs.shape != (setup.history.dim,):
        raise AssertionError(f"the env's observations have shape {obs.shape}, the history's states "
                             f"dimension {setup.history.dim}")
    action = np.asarray(setup.policy(obs), dtype=np.float64)
    if action.shape != (setup.partition.action_dim,) or not np.isfinite(action).all():
        raise AssertionError(f"the policy must map an observation to {setup.partition.action_dim} finite "
                             f"action values, got shape {action.shape}")


def check_env_passes_gymnasium_checker(task, **options) -> None:
    """The setup's env passes ``gymnasium.utils.env_checker.check_env`` (on the unwrapped env)."""
    from gymnasium.utils.env_checker import check_env

    case = _case(task, options)
    try:
        check_env(case.setup.env.unwrapped, skip_render_check=True)
    except AssertionError as exc:
        raise AssertionError(f"gymnasium's env checker: {exc}") from exc


def check_partition_fits_action_space(task, **options) -> None:
    """The partition covers the env's action vector: a 1-D Box of ``action_dim`` entries."""
    import gymnasium as gym

    case = _case(task, options)
    space, partition = case.setup.env.action_space, case.setup.partition
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise AssertionError(f"the env's action space must be a 1-D gymnasium Box, got {space}")
    if space.shape[0] != partition.action_dim:
        raise AssertionError(f"the partition has action_dim {partition.action_dim}, the env's actions "
                             f"have {space.shape[0]} entries")


def check_trial(task, **options) -> None:
    """``trial`` returns a [Trial][ioda.Trial] with an [ioda.User][] and an int (or None) reset seed."""
    trial = _case(task, options).first[0]
    if not isinstance(trial, Trial) or not isinstance(trial.user, User):
        raise AssertionError(f"trial must return an ioda.Trial whose user is an ioda.User, got {trial!r}")
    seed = trial.reset_seed
    if seed is not None:
        expect_valid(check_int, "trial's reset_seed (or None)", seed)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind in "fc")
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def check_results_deterministic(task, **options) -> None:
    """The same trial (seed, episode) run again gives the same record and results (but ``volatile``)."""
    case = _case(task, options)
    _, first, results = case.first
    _, again, results_again = case.run()
    if not np.array_equal(first.observations, again.observations, equal_nan=True):
        raise AssertionError("the same trial gave other observations when run again: seed every "
                             "random choice from the trial's rng or reset_seed")
    differ = sorted(key for key in set(results) | set(results_again) if key not in case.volatile
                    and not (key in results and key in results_again
                             and _same(results[key], results_again[key])))
    if differ:
        raise AssertionError(f"results {differ} differ between two runs of the same trial; a column "
                             "that measures time belongs in volatile")


def _scalars(row: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in row.items() if isinstance(value, SCALAR_TYPES)}


def check_result_columns(task, **options) -> None:
    """``results`` gives str-keyed scalars and arrays; ``main_metric`` and ``time_metric`` are numbers.

    Those two may come from the task's results or from every run's own columns
    (``Episode.summary``: ``steps``, ...).
    """
    case = _case(task, options)
    _, record, results = case.first
    if not isinstance(results, dict) or not all(isinstance(key, str) for key in results):
        raise AssertionError("results must return a dict with str keys")
    odd = sorted(key for key, value in results.items()
                 if not isinstance(value, (*SCALAR_TYPES, np.ndarray)))
    if odd:
        raise AssertionError(f"results {odd} must be scalars (bool, int, float, str) or numpy arrays")
    scalars = {**_scalars(record.summary()), **_scalars(results)}
    for attr in ("main_metric", "time_metric"):
        column = getattr(case.cls, attr)
        if column is None:
            continue
        if column not in scalars:
            raise AssertionError(f"{attr} {column!r} is not a scalar column of the results; they are "
                                 f"{', '.join(sorted(scalars))}")
        if isinstance(scalars[column], str):
            raise AssertionError(f"{attr} {column!r} must be a number, got {scalars[column]!r}")


def check_declared_columns(task, **options) -> None:
    """Each of ``columns`` (a name, or a pattern: ``bin_*_g``) is produced, or is a ``settings`` key."""
    case = _case(task, options)
    _, record, results = case.first
    produced = {*record.summary(), *results, *case.cls.settings}
    missing = [name for name in case.cls.columns if not fnmatch.filter(produced, name)]
    if missing:
        raise AssertionError(f"columns declares {missing}, which results does not produce "
                             f"(it produces {', '.join(sorted(produced))})")


def check_oracle_alignment(task, **options) -> None:
    """Each ``oracle_<label>`` is a ``(T,)`` bool array labelling the states the steps acted in.

    Entry ``t`` labels ``episode.observations[t]`` (see [ioda.Task][]): one per step, and
    none depends on the observation after the last step, which no step acted in. That
    is tried by results of the same episode with that observation replaced.
    """
    case = _case(task, options)
    trial, record, results = case.first
    labels = {key: value for key, value in results.items() if key.startswith(ORACLE_PREFIX)}
    for key, value in labels.items():
        arr = np.asarray(value)
        if arr.dtype != bool or arr.shape != (record.steps,):
            raise AssertionError(f"{key} must be a ({record.steps},) bool array, one label per step, "
                                 f"got {arr.dtype} {arr.shape}")
    if not labels or record.steps == 0:
        return
    space = case.setup.env.observation_space
    space.seed(case.seed)
    for _ in range(3):
        observations = record.observations.copy()
        observations[-1] = np.asarray(space.sample(), dtype=observations.dtype)
        moved = dataclasses.replace(record, observations=observations)
        relabelled = case.task.results(case.setup, trial, moved)
        changed = [key for key in labels if not np.array_equal(relabelled[key], labels[key])]
        if changed:
            raise AssertionError(f"{changed} changed with the observation after the last step: entry t "
                                 "must label episode.observations[t] (compute the labels from "
                                 "episode.observations[:-1])")


CHECKS = (check_class_attributes, check_config_folder, check_setup, check_env_passes_gymnasium_checker,
          check_partition_fits_action_space, check_trial, check_results_deterministic,
          check_result_columns, check_declared_columns, check_oracle_alignment)


def task_checks(task, *, overrides: dict[str, Any] | None = None, seed: int = 0,
                volatile: Iterable[str] = ()) -> Iterator[Check]:
    """The named checks of the [Task][ioda.Task] contract, sharing one set-up and its episodes.

    A class that fails ``check_class_attributes`` gets no other check: nothing else can
    run without its attributes and config folder.

    Args:
        task: a task class or instance.
        overrides: ``task.yaml`` keys to change for speed, e.g. ``{"max_steps": 30}``.
        seed: the seed of the checked trial.
        volatile: result columns that measure time, left out of the determinism check.

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
    """
    case = TaskCase(task, overrides=overrides, seed=seed, volatile=volatile)
    checks = CHECKS if not contract_problems(case.cls) else CHECKS[:1]
    for fn in checks:
        yield named(fn, case)
