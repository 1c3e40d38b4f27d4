"""A job whose episodes run several at a time in a gymnasium vector env (``vector_envs=N``).

``ioda-bench vector_envs=4`` runs the job's episodes four at a time: each sub-env of a
``SyncVectorEnv`` holds a copy of the task's env (and of its failure predicate), the
IODA step and the policy are asked once per step for every running sub-env
([VectorPartitionedControl][ioda.core.vector.VectorPartitionedControl]), and the next
episode starts in whichever sub-env is free. The job is written as
[Run.execute][ioda.bench.run.Run.execute] writes it: the same rows and columns, in
episode order; a row's numbers are the serial job's, timing columns aside
(``ioda_ms_per_step`` is the batched step's time shared by its rows). See the
[vector envs page](../vector.md) for what it gains.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from ioda.core.episode import Episode
from ioda.core.task import Trial
from ioda.core.validation import check_int
from ioda.core.vector import VectorPartitionedControl, run_episodes, sub_setups, vector_env


def execute_vectorized(run, out_dir: str | Path) -> dict[str, Any]:
    """Run ``run.cfg.episodes`` episodes ``run.cfg.vector_envs`` at a time; write the job; its summary.

    Args:
        run: the job's [Run][ioda.bench.run.Run].
        out_dir: the job's folder.

    Raises:
        IODAError: for a ``vector_envs`` that is not a positive integer, and for what
            cannot be batched: a stateful detector, a policy that reads its env, an env
            that cannot be copied (each names the part and says to run ``vector_envs=1``).
    """
    from ioda.bench.run import job_config, write_job

    cfg = run.cfg
    n = check_int("vector_envs (episodes run at a time)", cfg.get("vector_envs"), low=1)
    episodes = int(cfg.episodes)
    # The first episode's trial builds the user: bad user options fail now, before fitting.
    run.trial(0)
    step = run.step() if run.watching else None
    controller = run.controller()
    setups = sub_setups(run.setup, max(1, min(n, episodes)))
    env = VectorPartitionedControl(vector_env([s.env for s in setups]), controller,
                                   failures=[s.failure for s in setups])
    rows: list[dict[str, Any] | None] = [None] * episodes
    bar = tqdm(total=episodes, desc=f"{cfg.task.name}/{run.condition} x{len(setups)}",
               disable=not cfg.progress)

    def trial_of(episode: int, sub: int) -> Trial:
        return run.trial(episode, setups[sub])

    def finished(episode: int, trial: Trial, record: Episode, sub: int) -> None:
        # The sub-env's own setup: a task's results may read or step the env that ran it.
        rows[episode] = run.row(trial, record, episode=episode, step=step, setup=setups[sub])
        bar.update()

    try:
        run_episodes(env, trial_of, episodes, setups[0].max_steps,
                     expectation=setups[0].expectation, on_end=finished)
    finally:
        bar.close()
    return write_job(out_dir, rows, job_config(cfg))
