"""A job whose D grows: each episode the user drives joins the history before the next.

``ioda-bench grow=true`` replays the live use of a growing D (``ioda-play grow=true``):
under condition ``ioda``, episode ``i`` runs with D = the task's history extended by the
user's own episodes ``0..i-1`` of this job, the states the user saw
([episode_history][ioda.bench.growing.episode_history]). The step is extended in place
([IODA.extend][ioda.core.step.IODA.extend]) and waited for before the next episode, so a
job's results do not depend on how fast a background refit ran. Each row gets the column
``history_size``, the ``|D|`` that episode ran with.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ioda.core.episode import Episode
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.step import IODA

log = logging.getLogger("ioda.bench")


def episode_history(record: Episode, episode_id: int = 0, like: History | None = None) -> History:
    """The episode as a History: each state the user saw, its successor and the full action.

    Args:
        record: the episode.
        episode_id: the episode id its rows get.
        like: a history whose optional fields it matches (no ``next_states`` or
            ``actions`` where ``like`` has none), so that it can extend ``like``.

    Raises:
        IODAError: when the episode recorded no step.
    """
    if record.steps == 0:
        raise IODAError("the episode recorded no step; there is nothing to add to a history")
    obs = np.asarray(record.observations, dtype=np.float64)
    keep_next = like is None or like.next_states is not None
    keep_actions = like is None or like.actions is not None
    return History(obs[:-1], np.full(record.steps, episode_id, dtype=np.int64),
                   obs[1:] if keep_next else None,
                   np.asarray(record.actions, dtype=np.float64) if keep_actions else None)


def grow(step: IODA, record: Episode, *, background: bool = True) -> int:
    """Extend ``step``'s D by ``record`` as a new episode; how many states joined.

    An episode without a step adds nothing. With ``background`` the step's slow parts
    (a refit, an index rebuild) run in a background thread; call ``step.wait()`` before
    a result must not depend on them.
    """
    if record.steps == 0:
        return 0
    step.extend(episode_history(record, like=step.history), background=background)
    return record.steps


def own_step(run, history: History | None = None) -> IODA:
    """A step of its own for ``run``, fitted on a copy of ``history`` (default: the task's D).

    [Run.step][ioda.bench.run.Run.step] shares one step per history; extending that one
    would change what every other user of ``run.step()`` sees. The copy keys a step that
    only its grower extends (fitted artefacts still come from ``cache_dir``).
    """
    history = run.setup.history if history is None else history
    return run.step(History(history.states, history.episode_ids, history.next_states,
                            history.actions))


def growing_rows(run) -> tuple[list[dict[str, Any]], IODA | None]:
    """The rows of ``run``'s episodes with a growing D, and the grown step (None unless ``ioda``).

    Under ``ioda`` the step is fitted on the task's D, and after each episode it is
    extended by that episode and waited for (``step.wait()``), so episode ``i`` runs on
    D plus the episodes ``0..i-1`` and the rows follow from the seed alone. Under ``rl``
    and ``stop`` nothing projects onto D, so ``grow`` changes nothing: the rows are those
    of a plain job, with ``history_size`` the task's ``|D|``. Episodes run one after
    another (``vector_envs`` is ignored: each needs the D the last one left).
    """
    cfg = run.cfg
    if cfg.get("vector_envs", 1) > 1:
        log.warning("grow=true runs its episodes one after another: vector_envs=%s is ignored",
                    cfg.vector_envs)
    run.trial(0)  # bad user options fail now, before fitting
    step = own_step(run) if run.condition == "ioda" else None
    env = run.env(run.setup.controller("ioda", ioda=step) if step is not None else run.controller())
    rows = []
    for episode in tqdm(range(cfg.episodes), desc=f"{cfg.task.name}/{run.condition}/grow",
                        disable=not cfg.progress):
        trial = run.trial(episode)
        size = len(run.setup.history if step is None else step.history)
        record = run.episode(trial, env)
        rows.append(run.row(trial, record, episode=episode, step=step,
                            extra={"history_size": size}))
        if step is not None and episode + 1 < cfg.episodes:
            grow(step, record)
            step.wait()
    return rows, step


def execute_growing(run, out_dir: str | Path) -> dict[str, Any]:
    """Run ``cfg.episodes`` episodes of ``run`` with a growing D; write the job, return the summary.

    The rows are [growing_rows][ioda.bench.growing.growing_rows]'s (the columns of
    [Run.execute][ioda.bench.run.Run.execute] plus ``history_size``), written by
    [write_job][ioda.bench.run.write_job] with ``grow`` in the job's config.

    Args:
        run: the job's [Run][ioda.bench.run.Run] (its config has ``grow=true``).
        out_dir: the job folder.

    Returns:
        The job's summary.
    """
    from ioda.bench.run import job_config, write_job

    rows, _ = growing_rows(run)
    return write_job(out_dir, rows, job_config(run.cfg))
