"""The task contract: what a benchmark task gives a run of ``ioda-bench``.

A task is a plugin like a detector: a [ioda.Task][] subclass with a ``name``, returned
by a ``register_tasks`` hook implementation. ``ioda-bench`` and ``ioda-report`` find it
through [ioda.registry][]`("task")` and never name it. Registering must stay cheap:
import the physics, the policy's framework and torch inside [Task.setup][ioda.Task.setup],
not at the top of the module that registers the task.

A run of ``ioda-bench`` uses a task like this:

    setup = task.setup(cfg.task)                      # env, policy, history, partition, ...
    env = PartitionedControl(setup.env, setup.controller(condition, ioda=step))
    for episode in range(episodes):
        rng = np.random.default_rng([seed, episode])
        trial = task.trial(setup, make_user, rng, seed=seed, episode=episode)
        record = trial.run(env, setup.max_steps, setup.expectation)
        row = {**record.summary(), **task.results(setup, trial, record)}

([Run][ioda.bench.run.Run] is that recipe, for ``ioda-bench``, ``ioda-play`` and the scripts.)

The registry checks a task class when it loads it
([contract_problems][ioda.core.task.contract_problems]): a task that lacks a required class
attribute or its config folder is reported, refused when selected, and never breaks the
runs of other tasks. [check_task][ioda.testing.parametrize.check_task] checks the rest of
the contract by running the task.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ioda.core.controller import Controller
from ioda.core.episode import Episode, User, run_episode
from ioda.core.errors import IODAError
from ioda.core.expectation import UserExpectation
from ioda.core.history import History
from ioda.core.partition import Partition
from ioda.core.step import IODA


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
        load_critic: loads the policy's critic, ``(obs, full actions) -> values`` on a batch
            (for the ``value_gate`` monitor); None when the task ships none.
    """

    env: Any
    policy: Callable[[np.ndarray], np.ndarray]
    history: History
    partition: Partition
    max_steps: int
    failure: Callable[[np.ndarray], bool] | None = None
    expectation: UserExpectation | None = None
    load_critic: Callable[[], Callable[[np.ndarray, np.ndarray], np.ndarray]] | None = None

    def controller(self, condition: str, ioda: IODA | None = None,
                   partition: Partition | None = None, monitor: IODA | None = None) -> Controller:
        """The [Controller][ioda.Controller] of ``condition`` over this setup's policy, partition
        (or ``partition``) and failure predicate; ``ioda`` is the step under ``ioda``,
        ``monitor`` a step that only watches under ``rl`` or ``stop``."""
        return Controller(self.policy, partition or self.partition, condition, ioda=ioda,
                          failure=self.failure, monitor=monitor)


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

    def run(self, env, max_steps: int, expectation: UserExpectation | None = None,
            user: User | None = None) -> Episode:
        """This trial in ``env`` with the loop every task uses ([ioda.run_episode][]).

        ``user`` stands in for the trial's own (a person at the keyboard drives it live).
        """
        return run_episode(env, self.user if user is None else user, max_steps,
                           seed=self.reset_seed, options=self.reset_options,
                           expectation=expectation, succeeded=self.succeeded)


COMMON_KEYS = ("max_steps",)
"""Keys every task's ``task.yaml`` declares, so a sweep over tasks (``task=glob(*)``) may set them.

A sweep may set any other ``task.<key>`` too: a task that lacks that key fails its own
jobs with an error naming the key and the task's keys; the other tasks' jobs run.
"""


class Task:
    """A benchmark task.

    Class attributes:
        name: the task's name in configs (``task=<name>``); required.
        main_metric: the result column that ranks conditions and detectors; required.
        lower_is_better: whether a lower ``main_metric`` is better; required.
        time_metric: the column holding time on task (``None`` if none).
        settings: task config keys whose values are separate settings in the report
            (nav2d's ``variant``), compared within, never across.
        columns: the result columns the task promises, with what each means: columns
            of [results][ioda.Task.results] (a name may be a pattern, ``bin_*_g``), or
            ``settings`` keys; [check_task][ioda.testing.parametrize.check_task] checks that
            each is produced, and ``ioda-report`` prints what each means beside the results.
        default_user: the user a run gets unless the config names one (``user=...``);
            required, and ``conf_dir/user/<default_user>.yaml`` must exist.
        conf_dir: a folder holding ``task.yaml`` (the task's config node ``task``: its
            keys and defaults, typed by the defaults; it declares every key of
            [COMMON_KEYS][ioda.core.task.COMMON_KEYS] and of ``settings``),
            ``user/*.yaml`` (its users: ``_target_`` nodes that Hydra instantiates with
            ``_partial_``; user names are global across tasks), and optionally
            ``experiment/*.yaml`` (presets), ``study/*.yaml`` (study protocols for
            ``ioda-play +study=<name>``) and ``view.yaml`` (how ``ioda-play`` draws it);
            required.

    Oracle labels: an array ``oracle_<label>`` among the results is a ``(T,)`` bool array,
    one entry per step, where entry ``t`` labels ``episode.observations[t]``, the state
    step ``t`` acted in: the state whose ``episode.ood[t]`` and ``episode.detector_score[t]``
    the detector gave (never the observation the step led to). Compute them from
    ``episode.observations[:-1]``.
    """

    REQUIRED: ClassVar[tuple[str, ...]] = ("name", "main_metric", "lower_is_better",
                                           "default_user", "conf_dir")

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

    def replay_options(self, cfg, history: History, episode: int) -> dict[str, Any]:
        """The env's reset options that start episode ``episode`` of ``history`` (for replays of D).

        ``ioda-play``'s study replays watched rollouts with this; a task that cannot say
        how to reset its env to an episode's start keeps this default, which refuses.
        """
        raise IODAError(f"task {self.name!r} cannot replay rollouts of D: it does not say how to "
                        "reset its env to an episode's start (Task.replay_options); set "
                        "study.familiarization.episodes: [] to skip the replays")

    def report_figures(self, frame, root: Path, out_dir: Path) -> list[Path]:
        """Pictures for ``ioda-report`` drawn from the job folders under ``root``; none by default."""
        return []


def contract_problems(cls: type) -> list[str]:
    """What a task class lacks of the contract the registry checks: attributes and config folder.

    Checked: the required class attributes exist and have their types (``name`` an
    identifier), the optional ones have theirs, ``setup``, ``trial`` and ``results`` are
    defined, ``conf_dir/task.yaml`` holds a mapping declaring [COMMON_KEYS][ioda.core.task.COMMON_KEYS]
    and the ``settings`` keys, and ``conf_dir/user/<default_user>.yaml`` exists.

    Returns:
        One sentence per problem (empty when the class meets the contract).
    """
    problems = []
    missing = [attr for attr in Task.REQUIRED if not hasattr(cls, attr)]
    if missing:
        problems.append(f"missing class attribute(s) {', '.join(missing)} (required: "
                        f"{', '.join(Task.REQUIRED)}; see ioda.Task)")
    typed = {"name": (str,), "main_metric": (str,), "lower_is_better": (bool,),
             "default_user": (str,), "conf_dir": (str, Path), "time_metric": (str, type(None)),
             "settings": (tuple, list), "columns": (dict,)}
    for attr, types in typed.items():
        if hasattr(cls, attr) and not isinstance(getattr(cls, attr), types):
            value = getattr(cls, attr)
            accepted = " or ".join("None" if t is type(None) else t.__name__ for t in types)
            problems.append(f"class attribute {attr} must be {accepted}, got {value!r} "
                            f"({type(value).__name__})")
    name = getattr(cls, "name", None)
    if isinstance(name, str) and not name.isidentifier():
        problems.append(f"class attribute name must be an identifier, got {name!r}")
    settings = getattr(cls, "settings", ())
    if isinstance(settings, tuple | list) and not all(isinstance(k, str) for k in settings):
        problems.append(f"class attribute settings must hold strings (task.yaml keys), got {settings!r}")
    for method in ("setup", "trial", "results"):
        if getattr(cls, method, None) is getattr(Task, method):
            problems.append(f"method {method} is not defined (ioda.Task's raises NotImplementedError)")
    conf_dir = getattr(cls, "conf_dir", None)
    if isinstance(conf_dir, str | Path):
        problems += _conf_dir_problems(Path(conf_dir), getattr(cls, "default_user", None),
                                       tuple(k for k in settings if isinstance(k, str))
                                       if isinstance(settings, tuple | list) else ())
    return problems


def _conf_dir_problems(conf_dir: Path, default_user: Any, settings: tuple[str, ...]) -> list[str]:
    if not conf_dir.is_dir():
        return [f"conf_dir {str(conf_dir)!r} is not a folder"]
    path = conf_dir / "task.yaml"
    if not path.is_file():
        return [f"conf_dir {str(conf_dir)!r} holds no task.yaml (the task's config node)"]
    keys = _yaml_keys(path, path.stat().st_mtime_ns)
    if isinstance(keys, str):
        return [keys]
    problems = []
    missing = [k for k in (*COMMON_KEYS, *settings) if k not in keys]
    if missing:
        problems.append(f"{path} does not declare {', '.join(missing)} (every task declares "
                        f"{', '.join(COMMON_KEYS)}, and each settings key)")
    if "name" in keys:
        problems.append(f"{path} must not declare 'name' (the task's name is its class's name)")
    if isinstance(default_user, str) and not (conf_dir / "user" / f"{default_user}.yaml").is_file():
        problems.append(f"default_user {default_user!r} has no {conf_dir / 'user' / default_user}.yaml")
    return problems


@functools.lru_cache(maxsize=256)
def _yaml_keys(path: Path, mtime_ns: int) -> tuple[str, ...] | str:
    """The top-level keys of a YAML mapping, or a sentence saying why it is not one."""
    import yaml

    try:
        node = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        return f"{path} does not parse: {exc}"
    if node is None:
        node = {}
    if not isinstance(node, dict):
        return f"{path} must hold a mapping of keys to defaults, got {type(node).__name__}"
    return tuple(str(k) for k in node)
