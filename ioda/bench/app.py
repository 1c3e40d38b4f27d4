"""``ioda-bench``: one task under one condition, detector, metric, search and user.

Example::

    ioda-bench task=nav2d condition=ioda detector=deep_svdd metric=l1 search=kdtree
    ioda-bench -m condition=rl,stop,ioda task.variant=leave_penalty,return
"""

from __future__ import annotations

import importlib
import logging
import traceback
from pathlib import Path
from typing import Any

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from ioda.bench.configs import register_plugin_configs
from ioda.bench.results import read_complete, write_error, write_results
from ioda.core.validation import IODAError

TASKS = {"nav2d": "ioda.tasks.nav2d.runner", "pour": "ioda.tasks.pour.runner"}
RUN_OPTIONS = ("resume", "progress")
log = logging.getLogger("ioda.bench")


def task_module(name: str):
    """The runner module of task ``name``: ``prepare(cfg)`` and ``run_trial(ctx, cfg, i)``."""
    if name not in TASKS:
        raise IODAError(f"unknown task {name!r}; available: {', '.join(TASKS)}")
    return importlib.import_module(TASKS[name])


def config_columns(cfg: DictConfig) -> dict[str, Any]:
    """The config choices that identify a trial, as result columns."""
    return {"task": cfg.task.name, "variant": cfg.task.get("variant"),
            "condition": cfg.condition.name, "detector": cfg.detector.name,
            "metric": cfg.metric.name, "search": cfg.search.name, "user": cfg.user.name,
            "seed": cfg.seed}


def run(cfg: DictConfig, out_dir: str | Path) -> dict[str, Any]:
    """Run ``cfg.episodes`` trials and write results into ``out_dir``; returns the summary.

    Everything that can fail on bad input (files, dimensions, names) fails in
    ``prepare``, before the first trial. With ``resume=true``, a complete earlier run of
    the same config in ``out_dir`` is returned without running again.
    """
    config = OmegaConf.to_container(cfg, resolve=True)
    for key in RUN_OPTIONS:  # how to run, not what: excluded from the identity of a result
        config.pop(key, None)
    if cfg.resume and (done := read_complete(out_dir, config)) is not None:
        log.info("resume: %s already holds complete results; skipped", out_dir)
        return done
    torch.set_num_threads(1)
    task = task_module(cfg.task.name)
    ctx = task.prepare(cfg)
    columns = config_columns(cfg)
    step = getattr(ctx, "step", None)
    if step is not None:  # which search really ran (ioda.build may fall back to brute force)
        columns["search_used"] = step.search.name
        columns["search_fallback"] = step.search_fallback or ""
    rows = []
    for episode in tqdm(range(cfg.episodes), desc=f"{cfg.task.name}/{cfg.condition.name}",
                        disable=not cfg.progress):
        rows.append({**columns, "episode": episode, **task.run_trial(ctx, cfg, episode)})
    return write_results(out_dir, rows, config)


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as a two-column markdown table."""
    lines = ["| metric | value |", "| --- | --- |"]
    for key, value in summary.items():
        shown = f"{value:.4g}" if isinstance(value, float) else ("n/a" if value is None else value)
        lines.append(f"| {key} | {shown} |")
    return "\n".join(lines)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _main(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    out_dir = hydra_cfg.runtime.output_dir
    try:
        summary = run(cfg, out_dir)
    except Exception as exc:
        if hydra_cfg.mode != RunMode.MULTIRUN:
            raise
        # In a sweep, one failing job records its error and lets the others run.
        write_error(out_dir, config_columns(cfg), exc, traceback.format_exc())
        log.error("job %s failed: %s: %s", hydra_cfg.job.num, type(exc).__name__, exc)
        return
    print(format_summary(summary))
    print(f"results in {out_dir}")


def main() -> None:
    """Console entry point: register plugin configs, then hand over to Hydra."""
    register_plugin_configs()
    _main()


if __name__ == "__main__":
    main()
