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
from omegaconf import DictConfig, OmegaConf

from ioda.bench.app import RUN_OPTIONS, config_columns
from ioda.core.detection import run_detection
from ioda.core.episode import Episode
from ioda.core.files import atomic_path, atomic_write
from ioda.core.history import History
from ioda.core.results import write_results
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.validation import IODAError


def human(participant: Any) -> str:
    """The ``user`` column of a person's episodes."""
    return f"human:{participant}"


def job_config(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config that identifies a person's job (how it ran left out, as ioda-bench does)."""
    config = OmegaConf.to_container(cfg, resolve=True)
    for key in (*RUN_OPTIONS, "window", "device", "view", "append_history"):
        config.pop(key, None)
    return config


def episode_row(cfg: DictConfig, task: Task, setup: TaskSetup, trial: Trial, record: Episode, *,
                episode: int, step=None, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """One results row, as ``ioda-bench`` writes it, with ``user=human:<participant>``.

    ``step`` is the IODA step that ran (its search is recorded as ioda-bench records it);
    ``extra`` adds columns (timing, the study's answers).
    """
    columns = config_columns(cfg)
    columns["user"] = human(cfg.participant)
    if step is not None:  # what really ran, as ioda-bench records it
        provenance = step.provenance
        columns["search_used"] = provenance["search"]
        columns["search_fallback"] = provenance["search_fallback"] or ""
        columns["detector_shares_search"] = provenance["detector_shares_search"]
    return {**columns, "episode": episode, **record.summary(), **task.results(setup, trial, record),
            **(extra or {})}


def write_job(out_dir: str | Path, rows: list[dict[str, Any]], cfg: DictConfig) -> dict[str, Any]:
    """Write the rows as ioda-bench writes a job: the run's detection columns added, then the files."""
    detection = run_detection(rows)  # AUROC, TPR, FPR against the task's oracle labels
    return write_results(out_dir, [{**row, **detection} for row in rows], job_config(cfg))


def save_video(frames: list[np.ndarray], path: str | Path, fps: float) -> Path | None:
    """Write RGB ``frames`` to a looping GIF at ``fps``; None (nothing written) without frames."""
    from PIL import Image

    if not frames:
        return None
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    path = Path(path)
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(20, round(1000 / fps)), loop=0)
    return path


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


def episode_history(record: Episode, episode_id: int = 0) -> History:
    """The episode as a History: each state with its successor and the full action taken."""
    if record.steps == 0:
        raise IODAError("the episode recorded no step; there is nothing to add to a history")
    obs = np.asarray(record.observations, dtype=np.float64)
    return History(obs[:-1], np.full(record.steps, episode_id, dtype=np.int64), obs[1:],
                   np.asarray(record.actions, dtype=np.float64))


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
