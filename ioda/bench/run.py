"""One run put together from a composed config: the one recipe every app and script uses.

A [Run][ioda.bench.run.Run] builds the task's setup, the user factory, the IODA step,
the controllers, the partitioned-control env, the trials and the result rows, the same way
for ``ioda-bench`` ([execute][ioda.bench.run.Run.execute] is a whole job), ``ioda-play``
(its session drives the same trials live), the docs' screenshots and the scripts in
``benchmarks/``:

    run = Run(compose("config", ["task=nav2d", "condition=ioda"]))
    summary = run.execute("outputs/one")          # what ioda-bench does with a job
    trial = run.trial(0)                          # or piece by piece
    record = run.episode(trial, run.env(run.controller()))
    row = run.row(trial, record, episode=0, step=run.step())
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from ioda.bench.configs import artefact_cache, calibration_of, check_options, plugin_params, user_factory
from ioda.core.build import build
from ioda.core.controller import Controller
from ioda.core.detection import run_detection
from ioda.core.episode import Episode
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.lead_time import run_lead_time
from ioda.core.partition import Partition
from ioda.core.plugins import get_plugin
from ioda.core.results import write_results
from ioda.core.step import IODA
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.wrapper import PartitionedControl

RUN_OPTIONS = ("resume", "progress", "vector_envs")
"""Options that say how a job runs, not what: left out of the identity of its results."""
log = logging.getLogger("ioda.bench")


def config_columns(cfg: DictConfig) -> dict[str, Any]:
    """The config choices that identify a trial, as result columns.

    Besides the groups, each of the task's ``settings`` keys (nav2d's ``variant``) is a
    column of its own.
    """
    task = get_plugin("task", cfg.task.name)
    columns: dict[str, Any] = {"task": cfg.task.name}
    columns.update({key: cfg.task.get(key) for key in task.settings})
    columns.update({"condition": cfg.condition.name, "detector": cfg.detector.name,
                    "metric": cfg.metric.name, "search": cfg.search.name,
                    "user": cfg.user.name, "seed": cfg.seed})
    return columns


def step_columns(step: IODA | None) -> dict[str, Any]:
    """What really ran in the IODA step (a fallback search, knn on the projection's index)."""
    if step is None:
        return {}
    provenance = step.provenance
    return {"search_used": provenance["search"],
            "search_fallback": provenance["search_fallback"] or "",
            "detector_shares_search": provenance["detector_shares_search"],
            "calibration": provenance["calibration"]["method"]}


def job_config(cfg: DictConfig, exclude: Iterable[str] = ()) -> dict[str, Any]:
    """The resolved config that identifies a job's results: without `RUN_OPTIONS` and ``exclude``."""
    config = OmegaConf.to_container(cfg, resolve=True)
    for key in (*RUN_OPTIONS, *exclude):
        config.pop(key, None)
    return config


def write_job(out_dir: str | Path, rows: list[dict[str, Any]], config: dict[str, Any]) -> dict[str, Any]:
    """Write a job's rows with the run's detection columns added; returns the summary.

    The detection columns are the run's AUROC, TPR and FPR against the task's oracle
    labels ([run_detection][ioda.core.detection.run_detection]); a job whose detector
    watched the unaltered policy (``condition=rl monitor=true``) also gets its detection
    lead time ([run_lead_time][ioda.core.lead_time.run_lead_time]). The files are written
    by [write_results][ioda.core.results.write_results], ``summary.json`` last.
    """
    detection = run_detection(rows)
    if config.get("monitor") and (config.get("condition") or {}).get("name") == "rl":
        detection.update(run_lead_time(rows))
    return write_results(out_dir, [{**row, **detection} for row in rows], config)


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as a two-column markdown table."""
    lines = ["| metric | value |", "| --- | --- |"]
    for key, value in summary.items():
        shown = f"{value:.4g}" if isinstance(value, float) else ("n/a" if value is None else value)
        lines.append(f"| {key} | {shown} |")
    return "\n".join(lines)


class Run:
    """The task, its setup and the user factory of one config, and what is built from them.

    Everything that can fail on bad input (options, files, dimensions, names) fails here
    or in [execute][ioda.bench.run.Run.execute] before the first episode.

    Args:
        cfg: a composed ``ioda-bench`` (or ``ioda-play``) config.

    Attributes:
        cfg: the config.
        task: the task plugin, instantiated.
        make_user: the configured user class as a partial (see
            [user_factory][ioda.bench.configs.user_factory]).
        setup: the task's [TaskSetup][ioda.core.task.TaskSetup] for ``cfg.task``.
    """

    def __init__(self, cfg: DictConfig):
        check_options(cfg)
        import torch  # here, not at the top: `--help` stays fast

        torch.set_num_threads(1)
        self.cfg = cfg
        self.task: Task = get_plugin("task", cfg.task.name)()
        self.make_user: Callable[..., Any] = user_factory(cfg)
        self.setup: TaskSetup = self.task.setup(cfg.task)
        self._steps: list[tuple[History, IODA]] = []  # the history each step was fitted on

    @property
    def condition(self) -> str:
        """The config's condition."""
        return str(self.cfg.condition.name)

    @property
    def watching(self) -> bool:
        """Whether the config's detector runs: under ``ioda``, or under ``rl`` with ``monitor=true``."""
        return self.condition == "ioda" or (self.condition == "rl" and bool(self.cfg.get("monitor")))

    @property
    def seed(self) -> int:
        """The config's seed: trial ``i`` draws from ``default_rng([seed, i])``."""
        return int(self.cfg.seed)

    def trial(self, episode: int, setup: TaskSetup | None = None) -> Trial:
        """The task's trial ``episode`` under the config's seed (of ``setup``, default the run's)."""
        return self.task.trial(setup or self.setup, self.make_user,
                               np.random.default_rng([self.seed, episode]), seed=self.seed,
                               episode=episode)

    def step(self, history: History | None = None) -> IODA:
        """The configured IODA step fitted on ``history`` (default: the task's D), built once.

        Built whatever the config's condition (a study runs several); the detector, metric
        and search are the config's, fitted artefacts shared through ``cache_dir``.
        """
        history = self.setup.history if history is None else history
        for fitted_on, step in self._steps:
            if fitted_on is history:
                return step
        cfg = self.cfg
        step = build(history, cfg.detector.name, cfg.metric.name, cfg.search.name,
                     detector_params=self._detector_params(),
                     metric_params=plugin_params(cfg.metric),
                     search_params=plugin_params(cfg.search), cache=artefact_cache(cfg),
                     calibration=calibration_of(cfg), policy=self.setup.policy)
        self._steps.append((history, step))
        return step

    def _detector_params(self) -> dict[str, Any]:
        """The detector's options; a ``critic`` left unset is the task's policy's critic."""
        params = plugin_params(self.cfg.detector)
        name = self.cfg.detector.name
        if "critic" in get_plugin("detector", name).default_params() and params.get("critic") is None:
            if self.setup.load_critic is None:
                raise IODAError(f"detector {name!r} needs the policy's critic, and task "
                                f"{self.cfg.task.name!r} ships none for this policy; give "
                                "detector.critic=PATH (an SB3 SAC zip)")
            params["critic"] = self.setup.load_critic()
        return params

    def controller(self, condition: str | None = None, history: History | None = None, *,
                   setup: TaskSetup | None = None, partition: Partition | None = None) -> Controller:
        """The controller of ``condition`` (default: the config's).

        Args:
            condition: ``rl``, ``stop`` or ``ioda``.
            history: what IODA projects onto under ``ioda`` (default: the task's D).
            setup: whose policy, partition and failure predicate (default: the run's).
            partition: another partition of the action axes (a person driving every axis).
        """
        condition = self.condition if condition is None else condition
        setup = setup or self.setup
        step = self.step(history) if condition == "ioda" else None
        monitor = self.step(history) if condition == "rl" and self.cfg.get("monitor") else None
        return setup.controller(condition, ioda=step, partition=partition, monitor=monitor)

    def env(self, controller: Controller, env: Any = None) -> PartitionedControl:
        """``env`` (default: the setup's) under ``controller``: the user's axes are its actions."""
        return PartitionedControl(self.setup.env if env is None else env, controller)

    def episode(self, trial: Trial, env: PartitionedControl, setup: TaskSetup | None = None) -> Episode:
        """Run ``trial`` in ``env`` with the loop every task uses ([ioda.run_episode][])."""
        setup = setup or self.setup
        return trial.run(env, setup.max_steps, setup.expectation)

    def row(self, trial: Trial, record: Episode, *, episode: int, step: IODA | None = None,
            cfg: DictConfig | None = None, extra: dict[str, Any] | None = None,
            setup: TaskSetup | None = None) -> dict[str, Any]:
        """One results row: the config's columns, what the step ran, the episode's numbers.

        Args:
            trial: the trial that ran.
            record: its episode.
            episode: the row's ``episode`` column.
            step: the IODA step that ran (None under ``rl`` and ``stop``).
            cfg: the config the columns name (default: the run's; a study changes the
                condition per job).
            extra: more columns, last (timing, answers).
            setup: the setup whose env ran the episode (default: the run's; a vector env's
                sub-env has its own, which a task's results may read or step).
        """
        results = self.task.results(setup or self.setup, trial, record)
        return {**config_columns(self.cfg if cfg is None else cfg), **step_columns(step),
                "episode": episode, **record.summary(), **results, **(extra or {})}

    def execute(self, out_dir: str | Path) -> dict[str, Any]:
        """Run ``cfg.episodes`` episodes and write them into ``out_dir`` as a job; the summary.

        With ``grow=true`` each episode the user drives joins D before the next
        ([execute_growing][ioda.bench.growing.execute_growing]); with ``vector_envs=N`` the
        episodes run N at a time in a vector env ([execute_vectorized][ioda.bench.vector.execute_vectorized]).
        """
        if self.cfg.get("grow") and self.cfg.get("vector_envs", 1) > 1:
            raise IODAError("grow=true extends D after each episode for the next, so its episodes "
                            "cannot run at the same time; use vector_envs=1 with grow=true")
        if self.cfg.get("grow"):
            from ioda.bench.growing import execute_growing

            return execute_growing(self, out_dir)
        if self.cfg.get("vector_envs", 1) > 1:
            from ioda.bench.vector import execute_vectorized

            return execute_vectorized(self, out_dir)
        # The first episode's trial builds the user: bad user options fail now, before fitting.
        self.trial(0)
        step = self.step() if self.watching else None
        env = self.env(self.controller())
        rows = []
        for episode in tqdm(range(self.cfg.episodes), desc=f"{self.cfg.task.name}/{self.condition}",
                            disable=not self.cfg.progress):
            trial = self.trial(episode)
            rows.append(self.row(trial, self.episode(trial, env), episode=episode, step=step))
        return write_job(out_dir, rows, job_config(self.cfg))
