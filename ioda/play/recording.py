"""A person's episodes, written in the job format of ``ioda-bench``; and appended to a History.

A job folder of ``ioda-play`` holds what an ``ioda-bench`` job holds (``results.csv``,
``trajectories.npz``, ``summary.json`` last, through
[write_results][ioda.core.results.write_results], with the run's detection columns of
[run_detection][ioda.core.detection.run_detection]), one row per episode with
``user=human:<participant>``, plus per episode ``video_<episode>.gif`` and the key log
``keys_<episode>.json`` (which a [ScriptedDevice][ioda.play.devices.ScriptedDevice]
replays) and ``timing_<episode>.json`` (each tick, and each key event's arrival and the
time its step reached the env). ``ioda-report`` reads it like any other job.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from ioda.bench.growing import episode_history
from ioda.bench.run import Run
from ioda.bench.run import job_config as bench_job_config
from ioda.bench.run import write_job as bench_write_job
from ioda.core.episode import Episode
from ioda.core.errors import IODAError
from ioda.core.files import atomic_write
from ioda.core.history import History
from ioda.core.task import Trial
from ioda.core.video import save_video

PLAY_OPTIONS = ("window", "device", "view", "append_history")
"""How ``ioda-play`` runs (the window, the input device, ...): not part of a job's identity."""


def human(participant: Any) -> str:
    """The ``user`` column of a person's episodes."""
    return f"human:{participant}"


def job_config(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config that identifies a person's job (how it ran left out, as ioda-bench does)."""
    return bench_job_config(cfg, exclude=PLAY_OPTIONS)


def episode_row(run: Run, trial: Trial, record: Episode, *, episode: int, step=None,
                cfg: DictConfig | None = None, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """One results row, as ``ioda-bench`` writes it ([Run.row][ioda.bench.run.Run.row]), with
    ``user=human:<participant>``.

    ``step`` is the IODA step that ran (its search is recorded as ioda-bench records it);
    ``cfg`` the config the columns name (default: the run's); ``extra`` adds columns
    (timing, the study's answers).
    """
    row = run.row(trial, record, episode=episode, step=step, cfg=cfg, extra=extra)
    row["user"] = human((cfg or run.cfg).participant)
    return row


def write_job(out_dir: str | Path, rows: list[dict[str, Any]], cfg: DictConfig) -> dict[str, Any]:
    """Write the rows as ioda-bench writes a job ([write_job][ioda.bench.run.write_job])."""
    return bench_write_job(out_dir, rows, job_config(cfg))


def save_live_files(folder: str | Path, episode: int, live, fps: float) -> None:
    """A live episode's files beside its job: ``video_<episode>.gif`` (when frames were
    filmed), ``keys_<episode>.json`` and ``timing_<episode>.json``.

    ``live`` is the episode's [LiveUser][ioda.play.live.LiveUser].
    """
    folder = Path(folder)
    if live.frames:
        save_video(live.frames, folder / f"video_{episode}.gif", fps)
    save_json(folder / f"keys_{episode}.json", live.key_log)
    save_json(folder / f"timing_{episode}.json", live.stats.timing())


def save_json(path: str | Path, document: Any) -> Path:
    """Write ``document`` as indented JSON (whole or not at all)."""
    text = json.dumps(document, indent=2, default=_plain)
    return atomic_write(Path(path), lambda f: f.write(text.encode()))


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def append_episode(path: str | Path, record: Episode) -> History:
    """Append the episode to the History file ``path`` (created if missing) as a new episode.

    This is how a person's driven or watched rollouts become D. The file is rewritten whole;
    a history without next states or actions gets the episode's states only.
    """
    path = Path(path)
    if not path.exists():
        first = episode_history(record, 0)
        first.save(path)
        return first
    old = History.load(path)
    new = episode_history(record, int(old.episode_ids.max()) + 1)
    if old.dim != new.dim:
        raise IODAError(f"{path.name} holds states of dimension {old.dim}; this episode's have {new.dim}")

    def joined(field: str):
        a, b = getattr(old, field), getattr(new, field)
        return None if a is None else np.concatenate([a, b])

    merged = History(np.concatenate([old.states, new.states]), joined("episode_ids"),
                     joined("next_states"), joined("actions"))
    merged.save(path)
    return merged
