"""Hydra callbacks: each finished job of a sweep is reported, and failed jobs are counted."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, ClassVar

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from ioda.core.results import ERROR_JSON, IncompleteJob, read_job

log = logging.getLogger("ioda.bench")


class JobProgress(Callback):
    """Log ``job N finished|failed: overrides`` as each job of a multirun ends."""

    def __init__(self) -> None:
        self.finished = 0

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        from ioda.bench.app import refusal_folder

        self.finished += 1
        out = Path(config.hydra.runtime.output_dir)
        failed = job_return.status != JobStatus.COMPLETED or (out / ERROR_JSON).exists() or (
            refusal_folder(out) / ERROR_JSON).exists()
        overrides = " ".join(job_return.overrides or [])
        log.info("job %s %s (%d done in this process): %s", config.hydra.job.get("num", "-"),
                 "failed" if failed else "finished", self.finished, overrides)


class SweepFailures(Callback):
    """After a multirun, list the jobs that left an ``error.json``; ``ioda-bench`` then exits 1.

    A refused job (another writer's folder, a complete job of another config) left it
    beside its folder, in ``<folder>.refused`` (see [refusal_folder][ioda.bench.app.refusal_folder]).
    Jobs record their failure in their own folder and let the sweep go on, whichever
    launcher ran them (in this process, in joblib workers or on a cluster), so the sweep
    folder is what this reads.
    """

    failed: ClassVar[list[str]] = []

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep = Path(config.hydra.sweep.dir)
        for path in sorted(sweep.rglob(ERROR_JSON)):
            try:
                error = read_job(path.parent).error or "unreadable error.json"
            except (OSError, ValueError, KeyError, IncompleteJob):
                error = "unreadable error.json"
            SweepFailures.failed.append(f"{path.parent.relative_to(sweep)}: {error}")
        if SweepFailures.failed:
            print(f"{len(SweepFailures.failed)} job(s) of the sweep failed:")
            for line in SweepFailures.failed:
                print(f"  {line.splitlines()[0]}")
