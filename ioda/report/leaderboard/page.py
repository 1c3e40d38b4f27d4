"""A leaderboard from collected results: ranked, drawn, written as JSON, rendered."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from ioda.report.leaderboard.document import clean, to_document, write_document
from ioda.report.leaderboard.entries import rank
from ioda.report.leaderboard.lead import lead_times
from ioda.report.leaderboard.markdown import render
from ioda.report.leaderboard.plots import plot_improvement, plot_profile

OWN_DETECTOR = """## Put your own detector on it

1. Install the package that registers it (through the `ioda` entry-point group; the docs'
   *Write a plugin* page shows one) into the environment that runs the sweep;
   `python -c "import ioda; print(sorted(ioda.registry('detector')))"` lists it.
2. Run the task's leaderboard preset, `ioda-bench +experiment=leaderboard_{task}`: its
   `detector=glob(*)` sweeps every registered detector, so the new one runs beside the
   built-ins. `detector=a,b` on the command line replaces the glob with the detectors named
   (`detector=mine,deep_svdd,never,always` keeps the references).
3. Run `ioda-report` on the sweep folder, then `python -m ioda.report.leaderboard
   SWEEP/report/results.csv --task {task} --out DIR`: it writes `DIR/leaderboard.md`,
   `DIR/leaderboard.json` and the pictures under `DIR/img/`, and nothing else."""


def leaderboard(frame: pd.DataFrame, task: str, main: str, img_dir: str | Path, *,
                image_prefix: str = "", columns: tuple[str, ...] = (), reps: int = 2000,
                seed: int = 0) -> dict[str, Any] | None:
    """The leaderboard document of ``task`` in ``frame``, its pictures drawn in ``img_dir``.

    ``image_prefix`` is the pictures' folder as the page will name it; the share of steps
    flagged and any ``columns`` get a per-setting table each. None with fewer than two
    detectors.
    """
    extra = ("flagged_fraction", *[c for c in columns if c != "flagged_fraction"])
    ranking = rank(frame, task, main, reps=reps, seed=seed, extra=extra)
    if len(ranking.entries) < 2:
        return None
    img_dir = Path(img_dir)
    profile = plot_profile(ranking.entries, img_dir / f"{task}_profile.png", main)
    images = {"profile": f"{image_prefix}{profile.name}",
              "improvement": f"{image_prefix}{task}_improvement.png"}
    document = to_document(ranking, task, main, images=images)
    document["lead_time"] = clean(lead_times(frame, task))
    plot_improvement(document, img_dir / f"{task}_improvement.png")
    return document


def section(frame: pd.DataFrame, task: str, main: str, out_dir: str | Path, *,
            image_prefix: str = "", heading: str = "###",
            columns: tuple[str, ...] = ()) -> list[str]:
    """Markdown lines of the leaderboard of ``task`` for a report in ``out_dir``, where its
    pictures and its JSON (``<task>_leaderboard.json``) are written too."""
    document = leaderboard(frame, task, main, out_dir, image_prefix=image_prefix, columns=columns)
    if document is None:
        return []
    write_document(document, Path(out_dir) / f"{task}_leaderboard.json")
    return render(document, heading).splitlines() + [""]


def page(document: dict[str, Any], title: str, intro: str = "") -> str:
    """A whole leaderboard page: title, ``intro``, the leaderboard, how to join it."""
    parts = [f"# {title}", ""]
    if intro.strip():
        parts += [intro.strip(), ""]
    parts += [render(document, "##"), OWN_DETECTOR.format(task=document["task"]), ""]
    return "\n".join(parts)
