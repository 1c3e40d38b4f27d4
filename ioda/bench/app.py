"""``ioda-bench``: one task under one condition, detector, metric, search and user.

Example:

    ioda-bench task=nav2d condition=ioda detector=deep_svdd metric=l1 search=kdtree
    ioda-bench -m condition=rl,stop,ioda task.variant=leave_penalty,return
"""

from __future__ import annotations

import logging
import sys
import traceback
from pathlib import Path
from typing import Any

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from ioda.bench.configs import (
    BENCH_GROUPS,
    build_step,
    check_options,
    register_help_resolver,
    register_plugin_configs,
    user_factory,
)
from ioda.bench.help import app_help, wants_help
from ioda.core.controller import Controller
from ioda.core.detection import run_detection
from ioda.core.episode import run_episode
from ioda.core.plugins import get_plugin
from ioda.core.results import ERROR_JSON, read_complete, write_error, write_results
from ioda.core.wrapper import PartitionedControl

RUN_OPTIONS = ("resume", "progress")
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


def run(cfg: DictConfig, out_dir: str | Path) -> dict[str, Any]:
    """Run ``cfg.episodes`` episodes and write results into ``out_dir``; returns the summary.

    Everything that can fail on bad input (files, dimensions, names) fails in the
    task's ``setup``, before the first episode. With ``resume=true``, a complete earlier
    run of the same config in ``out_dir`` is returned without running again.
    """
    check_options(cfg)
    config = OmegaConf.to_container(cfg, resolve=True)
    for key in RUN_OPTIONS:  # how to run, not what: excluded from the identity of a result
        config.pop(key, None)
    if cfg.resume and (done := read_complete(out_dir, config)) is not None:
        log.info("resume: %s already holds complete results; skipped", out_dir)
        return done
    import torch  # here, not at the top: `ioda-bench --help` stays fast

    torch.set_num_threads(1)
    task = get_plugin("task", cfg.task.name)()
    make_user = user_factory(cfg)
    setup = task.setup(cfg.task)
    # The first episode's trial builds the user: bad user options fail now, before fitting.
    task.trial(setup, make_user, np.random.default_rng([int(cfg.seed), 0]), seed=int(cfg.seed),
               episode=0)
    step = build_step(cfg, setup.history)
    columns = config_columns(cfg)
    if step is not None:  # what really ran: a fallback search, knn on the projection's index
        provenance = step.provenance
        columns["search_used"] = provenance["search"]
        columns["search_fallback"] = provenance["search_fallback"] or ""
        columns["detector_shares_search"] = provenance["detector_shares_search"]
    controller = Controller(setup.policy, setup.partition, cfg.condition.name, ioda=step,
                            failure=setup.failure)
    env = PartitionedControl(setup.env, controller)
    rows = []
    for episode in tqdm(range(cfg.episodes), desc=f"{cfg.task.name}/{cfg.condition.name}",
                        disable=not cfg.progress):
        rng = np.random.default_rng([int(cfg.seed), episode])
        trial = task.trial(setup, make_user, rng, seed=int(cfg.seed), episode=episode)
        record = run_episode(env, trial.user, setup.max_steps, seed=trial.reset_seed,
                             options=trial.reset_options, expectation=setup.expectation,
                             succeeded=trial.succeeded)
        rows.append({**columns, "episode": episode, **record.summary(),
                     **task.results(setup, trial, record)})
    detection = run_detection(rows)  # the run's AUROC, TPR, FPR against the task's oracle labels
    return write_results(out_dir, [{**row, **detection} for row in rows], config)


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as a two-column markdown table."""
    lines = ["| metric | value |", "| --- | --- |"]
    for key, value in summary.items():
        shown = f"{value:.4g}" if isinstance(value, float) else ("n/a" if value is None else value)
        lines.append(f"| {key} | {shown} |")
    return "\n".join(lines)


def _job(cfg: DictConfig, out_dir: str, sweep: bool) -> None:
    """Run one job; in a sweep, a failing job records its error and lets the others run."""
    try:
        summary = run(cfg, out_dir)
    except Exception as exc:
        if not sweep:
            raise
        write_error(out_dir, config_columns(cfg), exc, traceback.format_exc())
        log.error("job in %s failed: %s: %s", out_dir, type(exc).__name__, exc)
        return
    print(format_summary(summary))
    print(f"results in {out_dir}")


def _isolated_job(cfg: DictConfig, out_dir: str) -> None:
    """A sweep job in a child process, so a native crash (a C++ abort) fails only this job.

    The child records Python errors itself; when it dies by a signal or exits without a
    record, the parent writes ``error.json`` naming how it died, and the sweep goes on.
    """
    import multiprocessing
    import signal

    child = multiprocessing.get_context("fork").Process(target=_job, args=(cfg, out_dir, True))
    child.start()
    child.join()
    if child.exitcode == 0 or (Path(out_dir) / ERROR_JSON).exists():
        return
    code = child.exitcode
    how = (f"signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}")
    crash = RuntimeError(f"the job's process died ({how}): a native crash, e.g. an assertion "
                         "in a C or C++ library")
    write_error(out_dir, config_columns(cfg), crash, "")
    log.error("job in %s crashed: %s", out_dir, how)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    out_dir = hydra_cfg.runtime.output_dir
    if hydra_cfg.mode == RunMode.MULTIRUN:
        _isolated_job(cfg, out_dir)
    else:
        _job(cfg, out_dir, sweep=False)


def main() -> None:
    """Console entry point: register plugin configs, hand over to Hydra, exit 1 if a sweep job failed."""
    register_plugin_configs()
    register_help_resolver(BENCH_GROUPS)
    if wants_help(sys.argv[1:]):
        print(app_help("config", sys.argv[1:]))
        return
    from ioda.bench.callbacks import SweepFailures

    SweepFailures.failed.clear()
    _main()
    if SweepFailures.failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
