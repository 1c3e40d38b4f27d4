"""A Hydra callback that reports each finished job of a sweep, with its status."""

from __future__ import annotations

import logging
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger("ioda.bench")


class JobProgress(Callback):
    """Log ``job N finished|failed: overrides`` as each job of a multirun ends."""

    def __init__(self) -> None:
        self.finished = 0

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        self.finished += 1
        status = "finished" if job_return.status == JobStatus.COMPLETED else "failed"
        overrides = " ".join(job_return.overrides or [])
        log.info("job %s %s (%d done in this process): %s", config.hydra.job.get("num", "-"),
                 status, self.finished, overrides)
