"""One leaderboard over several tasks: each task rescaled on its own, every task weighing the same.

Each task is ranked by its own leaderboard ([rank][ioda.report.leaderboard.entries.rank]):
its runs rescaled within each setting and policy seed. A detector's score across tasks is
the mean over tasks of its score in each task, so a task with many settings counts no
more than one with few; its 95% CI is a stratified bootstrap with the policy seeds
redrawn within every (task, setting). The tasks *agree* on a pair of detectors when each
task that separates them (its paired CI excludes 0) puts them in the same order, and
*disagree* when two tasks separate them in opposite orders.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy import stats

from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, save_figure
from ioda.core.plugins import registry
from ioda.report.leaderboard.document import clean, paired
from ioda.report.leaderboard.entries import Ranking, rank
from ioda.stats.aggregate import check_bootstrap, percentile_interval

Interval = tuple[float, float, float]


@dataclass
class AcrossEntry:
    """One detector across tasks: its score with CI, and its score in each task."""

    detector: str
    score: Interval
    tasks: dict[str, Interval] = field(default_factory=dict)


@dataclass
class Across:
    """The entries (best first), each task's own ranking, and how the tasks agree."""

    entries: list[AcrossEntry]
    rankings: dict[str, Ranking]
    kendall: dict[tuple[str, str], float]
    agree: list[tuple[str, str]]
    disagree: list[tuple[str, str, str, str]]  # (a, b, task where a > b, task where b > a)


def rank_across(frame: pd.DataFrame, *, reps: int = 2000, seed: int = 0,
                confidence: float = 0.95) -> Across:
    """Rank the detectors of every task in ``frame`` (one row per episode or per run).

    Raises:
        IODAError: with fewer than two registered tasks, or a task with fewer than two
            detectors run per policy seed.
    """
    check_bootstrap(reps, confidence)
    tasks = sorted(str(t) for t in frame["task"].dropna().unique()) if "task" in frame else []
    unknown = [t for t in tasks if t not in registry("task")]
    if unknown or len(tasks) < 2:
        raise IODAError(f"a leaderboard across tasks needs two or more registered tasks; the "
                        f"results hold {tasks}" + (f" ({unknown} not registered)" if unknown else ""))
    rankings = {t: rank(frame, t, registry("task")[t].main_metric, reps=reps, seed=seed)
                for t in tasks}
    for t, r in rankings.items():
        if len(r.entries) < 2 or not any(e.units for e in r.entries):
            raise IODAError(f"task {t!r} has fewer than two detectors run on shared policy seeds "
                            "(a policy_seed column): nothing to rescale on")
    names = sorted({e.detector for r in rankings.values() for e in r.entries})
    rng = np.random.default_rng(seed)
    entries = []
    for name in names:
        per_task, draws = {}, []
        for t, r in rankings.items():
            entry = next((e for e in r.entries if e.detector == name), None)
            if entry is None or not entry.units:
                continue
            per_task[t] = tuple(map(float, entry.score))
            settings = [np.array(list(v.values())) for v in entry.units.values()]
            draws.append(np.mean([a[rng.integers(len(a), size=(reps, len(a)))].mean(axis=1)
                                  for a in settings], axis=0))
        point = float(np.mean([s[0] for s in per_task.values()]))
        low, high = percentile_interval(np.mean(draws, axis=0), confidence)
        entries.append(AcrossEntry(name, (point, low, high), per_task))
    entries.sort(key=lambda e: (-len(e.tasks), -e.score[0], e.detector))
    return Across(entries, rankings, *_agreement(rankings, confidence))


def _agreement(rankings: dict[str, Ranking], confidence: float):
    """Kendall's tau between every two tasks' orders, and the pairs they agree and disagree on."""
    order = {t: [e.detector for e in r.entries] for t, r in rankings.items()}
    kendall = {}
    for a, b in combinations(sorted(rankings), 2):
        shared = [d for d in order[a] if d in order[b]]
        if len(shared) >= 2:
            tau = stats.kendalltau([order[a].index(d) for d in shared],
                                   [order[b].index(d) for d in shared]).statistic
            kendall[(a, b)] = float(tau)
    wins: dict[tuple[str, str], dict[str, int]] = {}  # (x, y) sorted -> task -> +1 x>y, -1 y>x
    for t, r in rankings.items():
        for p in paired(r, confidence) or []:
            if p["separated"]:
                x, y = sorted((p["better"], p["worse"]))
                wins.setdefault((x, y), {})[t] = 1 if p["better"] == x else -1
    agree, disagree = [], []
    for (x, y), by_task in sorted(wins.items()):
        ahead = [t for t, w in by_task.items() if w > 0]
        behind = [t for t, w in by_task.items() if w < 0]
        if ahead and behind:
            disagree.append((x, y, ahead[0], behind[0]))
        elif len(by_task) == len(rankings):
            agree.append((x, y) if ahead else (y, x))
    return kendall, agree, disagree


TAUS = np.linspace(0.0, 1.0, 101)


def plot_profiles(across: Across, path: str | Path, taus: np.ndarray = TAUS) -> Path:
    """Performance profiles of the rescaled runs, every task weighing the same: for each tau,
    the mean over tasks of the share of a detector's runs above tau (Agarwal et al. 2021)."""
    fig = Figure(figsize=(6.0, 3.8))
    ax = fig.subplots()
    for entry in across.entries:
        shares = []
        for r in across.rankings.values():
            mine = next((e for e in r.entries if e.detector == entry.detector), None)
            if mine is None or not mine.units:
                continue
            runs = [np.array(list(v.values())) for v in mine.units.values()]
            shares.append(np.mean([(a[:, None] > taus[None, :]).mean(0) for a in runs], axis=0))
        if shares:
            ax.plot(taus, np.mean(shares, axis=0), lw=1.5, label=entry.detector)
    ax.set_xlabel("rescaled run (0: the worst detector on that policy, 1: the best) tau")
    ax.set_ylabel("share of runs above tau")
    ax.set_title(f"performance profiles across {', '.join(across.rankings)}", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def render_across(across: Across, image: str | None = None) -> str:
    """The Markdown of a leaderboard across tasks."""
    tasks = list(across.rankings)

    def cell(value: Interval | None) -> str:
        return "" if value is None else f"{value[0]:.2f} [{value[1]:.2f}, {value[2]:.2f}]"

    head = ["rank", "detector", "score across tasks [95% CI]", *[f"{t} [95% CI]" for t in tasks]]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    for i, e in enumerate(across.entries, 1):
        lines.append("| " + " | ".join([str(i), f"`{e.detector}`", cell(e.score),
                                        *[cell(e.tasks.get(t)) for t in tasks]]) + " |")
    missing = [f"`{e.detector}` ({', '.join(t for t in tasks if t not in e.tasks)})"
               for e in across.entries if len(e.tasks) < len(tasks)]
    text = ["Each task's score is its own leaderboard's (runs rescaled within each setting and "
            "policy seed); the score across tasks is their mean, every task weighing the same, "
            "with a stratified-bootstrap 95% CI (policy seeds redrawn within every task and "
            "setting).", "", *lines, ""]
    if missing:
        text += ["Not run on every task, so ranked below those that were: "
                 + "; ".join(missing) + ".", ""]
    text += ["Kendall's tau between the tasks' orders: "
             + "; ".join(f"{a} vs {b} {tau:.2f}" for (a, b), tau in across.kendall.items()) + ".",
             "", "Where the tasks agree (every task separates the pair, by its paired CI, in the "
             "same order): " + (", ".join(f"`{a}` > `{b}`" for a, b in across.agree) or "nowhere")
             + ".", "", "Where they disagree (two tasks separate the pair in opposite orders): "
             + ("; ".join(f"`{a}` > `{b}` on {ta}, `{b}` > `{a}` on {tb}"
                          for a, b, ta, tb in across.disagree) or "nowhere") + ".", ""]
    if image:
        text += [f"![performance profiles across tasks]({image})", ""]
    return "\n".join(text)


def to_json(across: Across) -> dict:
    """The leaderboard across tasks as a JSON-ready dict."""
    def interval(v: Interval) -> dict:
        return {"point": v[0], "low": v[1], "high": v[2]}

    return clean({
        "format": "ioda-leaderboard-across/1", "tasks": list(across.rankings),
        "entries": [{"rank": i, "detector": e.detector, "score": interval(e.score),
                     "tasks": {t: interval(v) for t, v in e.tasks.items()}}
                    for i, e in enumerate(across.entries, 1)],
        "kendall": [{"a": a, "b": b, "tau": tau} for (a, b), tau in across.kendall.items()],
        "agree": [{"better": a, "worse": b} for a, b in across.agree],
        "disagree": [{"a": a, "b": b, "a_ahead_on": ta, "b_ahead_on": tb}
                     for a, b, ta, tb in across.disagree],
    })


def main(argv: list[str] | None = None) -> int:
    """``python -m ioda.report.leaderboard.across RUNS.csv... --out DIR``: the page and its JSON."""
    import argparse
    import json
    import os

    parser = argparse.ArgumentParser(prog="python -m ioda.report.leaderboard.across",
                                     description="One leaderboard over several tasks' results "
                                                 "(results.csv or leaderboard runs CSVs).")
    parser.add_argument("source", type=Path, nargs="+", help="CSV files, one or more tasks each")
    parser.add_argument("--out", type=Path, required=True, help="the folder to write into")
    parser.add_argument("--name", default="leaderboard_tasks", help="file name, without suffix")
    parser.add_argument("--img", type=Path, default=None, help="pictures (default: OUT/img)")
    parser.add_argument("--intro", type=Path, nargs="*", default=[], help="Markdown put on top")
    parser.add_argument("--title", default="Leaderboard across tasks")
    parser.add_argument("--detectors", nargs="*", default=None,
                        help="rank only these detectors (default: every one in the results)")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap samples")
    args = parser.parse_args(argv)
    frames = [pd.read_csv(p).assign(job=lambda f, i=i: f"{i}:" + f["job"].astype(str))
              for i, p in enumerate(args.source)]
    frame = pd.concat(frames, ignore_index=True)
    if args.detectors is not None:
        frame = frame[frame["detector"].astype(str).isin(args.detectors)]
    across = rank_across(frame, reps=args.reps)
    img = args.img if args.img is not None else args.out / "img"
    picture = plot_profiles(across, img / f"{args.name}_profile.png")
    intro = "\n\n".join(p.read_text().strip() for p in args.intro)
    text = "\n".join([f"# {args.title}", "", *([intro, ""] if intro else []),
                      render_across(across, os.path.relpath(picture, args.out))])
    document = json.dumps(to_json(across), indent=1, allow_nan=False) + "\n"
    atomic_write(args.out / f"{args.name}.json", lambda f: f.write(document.encode()))
    atomic_write(args.out / f"{args.name}.md", lambda f: f.write(text.encode()))
    print(f"{len(across.entries)} detectors across {len(across.rankings)} tasks -> "
          f"{args.out / args.name}.md, .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
