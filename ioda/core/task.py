"""The task contract: what a benchmark task gives a run of ``ioda-bench``.

A task is a plugin like a detector: a [ioda.Task][] subclass with a ``name``, returned
by a ``register_tasks`` hook implementation. ``ioda-bench`` and ``ioda-report`` find it
through [ioda.registry][]`("task")` and never name it. Registering must stay cheap:
import the physics, the policy's framework and torch inside [Task.setup][ioda.Task.setup],
not at the top of the module that registers the task.

A run of ``ioda-bench`` uses a task like this:

    setup = task.setup(cfg.task)                      # env, policy, history, partition, ...
    controller = Controller(setup.policy, setup.partition, condition, ioda=step,
                            failure=setup.failure)
    env = PartitionedControl(setup.env, controller)
    for episode in range(episodes):
        rng = np.random.default_rng([seed, episode])
        trial = task.trial(setup, make_user, rng, seed=seed, episode=episode)
        record = run_episode(env, trial.user, setup.max_steps, seed=trial.reset_seed,
                             options=trial.reset_options, expectation=setup.expectation,
                             succeeded=trial.succeeded)
        row = {**record.summary(), **task.results(setup, trial, record)}
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ioda.core.episode import Episode, User
from ioda.core.expectation import UserExpectation
from ioda.core.history import History
from ioda.core.partition import Partition


@dataclass
class TaskSetup:
    """What every episode of one run shares; a task may subclass it to add its own.

    Attributes:
        env: the gymnasium env (unwrapped by ioda: the run wraps it in
            [ioda.PartitionedControl][]).
        policy: ``obs -> full action`` callable.
        history: the history D the user has watched (and IODA projects onto).
        partition: which action axes the user drives.
        max_steps: the step budget of one episode.
        failure: ``obs -> bool``, the STOP condition's failure predicate.
        expectation: the user's expected next state W, for the expectation deviation.
    """

    env: Any
    policy: Callable[[np.ndarray], np.ndarray]
    history: History
    partition: Partition
    max_steps: int
    failure: Callable[[np.ndarray], bool] | None = None
    expectation: UserExpectation | None = None


@dataclass
class Trial:
    """One episode's set-up: its user, how to reset the env, and what counts as success.

    Attributes:
        user: the user of this episode.
        reset_seed: seed of the env's reset.
        reset_options: options of the env's reset.
        succeeded: ``(obs, info) -> bool``; None when only the env ends the episode.
        extras: anything the task's [Task.results][ioda.Task.results] needs again.
    """

    user: User
    reset_seed: int | None = None
    reset_options: dict[str, Any] | None = None
    succeeded: Callable[[np.ndarray, dict[str, Any]], bool] | None = None
    extras: dict[str, Any] = field(default_factory=dict)


class Task:
    """A benchmark task.

    Class attributes:
        name: the task's name in configs (``task=<name>``).
        main_metric: the result column that ranks conditions and detectors.
        lower_is_better: whether a lower ``main_metric`` is better.
        time_metric: the column holding time on task (``None`` if none).
        settings: task config keys whose values are separate settings in the report
            (nav2d's ``variant``), compared within, never across.
        columns: per-trial result columns from [results][ioda.Task.results], with
            what each means.
        default_user: the user a run gets unless the config names one (``user=...``).
        conf_dir: a folder holding ``task.yaml`` (the task's config node ``task``: its
            keys and defaults) and ``user/*.yaml`` (its users: ``_target_`` nodes that
            Hydra instantiates with ``_partial_``; user names are global across tasks).
    """

    name: ClassVar[str]
    main_metric: ClassVar[str]
    lower_is_better: ClassVar[bool]
    time_metric: ClassVar[str | None] = None
    settings: ClassVar[tuple[str, ...]] = ()
    columns: ClassVar[dict[str, str]] = {}
    default_user: ClassVar[str]
    conf_dir: ClassVar[Path]

    def setup(self, cfg) -> TaskSetup:
        """Load the env, the policy, the history and the rest, from the task's config node.

        Everything that can fail on bad input should fail here, before the first episode.
        """
        raise NotImplementedError

    def trial(self, setup: TaskSetup, make_user: Callable[..., User], rng: np.random.Generator,
              *, seed: int, episode: int) -> Trial:
        """One episode: build its user with ``make_user(**per-episode arguments)``.

        ``make_user`` is the configured user (a ``functools.partial`` of its class with
        the config's keyword arguments); ``rng`` is seeded by ``(seed, episode)``.
        """
        raise NotImplementedError

    def results(self, setup: TaskSetup, trial: Trial, episode: Episode) -> dict[str, Any]:
        """The task's own result columns (scalars) and arrays (trajectories) of one episode."""
        raise NotImplementedError

    def report_figures(self, frame, root: Path, out_dir: Path) -> list[Path]:
        """Pictures for ``ioda-report`` drawn from the job folders under ``root``; none by default."""
        return []
