"""A leaderboard of detectors: ranked by a task's continuous score, beside detection numbers.

Built from collected results (one row per episode) of IODA runs that differ in their
detector. A *run* is one job (a detector in one setting with one policy seed); its
score is the mean over its episodes. Settings (the task's ``settings``, nav2d's variant
and level, and the user where a sweep varies it) are the strata and policy seeds the runs,
as in Agarwal et al. (2021):

- **IQM** of every run's score, with a stratified-bootstrap 95% CI (seeds redrawn
  within each setting), ranks the detectors (the mean breaks ties);
- the **mean** over settings, with a Student-t 95% CI across policy seeds;
- the detection numbers of [ioda.core.detection][]: AUROC of the score against each
  oracle label, TPR and FPR at the detector's threshold, the share of steps flagged;
- the per-step cost of the IODA step;
- per setting, the mean score and the share of steps flagged (and any other columns
  asked for), so a sweep over a task's severity levels shows where the policy alone
  starts to fail and where each detector starts to flag.

`write_leaderboard` also draws a performance profile (the share of runs above each
score) and explains each rank in a sentence from the measured numbers. The docs'
Leaderboard page is this module's output:

    python -m ioda.report.leaderboard outputs/leaderboard_nav2d/report/results.csv \\
        --out docs/leaderboard.md --img docs/img/leaderboard

``--runs`` also writes the runs (one row per job); given that CSV instead of the
episodes, the page comes out the same.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ioda.core.files import atomic_write, save_figure  # noqa: E402
from ioda.core.plugins import registry  # noqa: E402
from ioda.core.validation import IODAError  # noqa: E402
from ioda.report.aggregate import (  # noqa: E402
    iqm,
    performance_profile,
    stratified_bootstrap_ci,
)
from ioda.report.stats import mean_ci  # noqa: E402

REPLICATE = "policy_seed"  # the column naming a run's independently trained policy
COST = "ioda_ms_per_step"
TAUS = np.linspace(0.0, 1.0, 101)


@dataclass
class Entry:
    """One detector's row of the leaderboard (``lower``: its metric is better when lower)."""

    detector: str
    runs: int
    iqm: tuple[float, float, float]
    mean: tuple[float, float]
    success: tuple[float, float]
    detection: dict[str, tuple[float, float]]
    cost: float
    by_setting: dict[str, tuple[float, float]] = field(default_factory=dict)
    extra: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)
    strata: list[np.ndarray] = field(default_factory=list, repr=False)
    lower: bool = False


def lower_is_better(task: str) -> bool:
    """Whether the task's main metric is better when lower (pour error); False if unknown."""
    cls = registry("task").get(task)
    return bool(cls is not None and cls.lower_is_better)


def _setting_keys(frame: pd.DataFrame, task: str) -> list[str]:
    """The task's setting keys present in ``frame``, and ``user`` where the sweep varies it."""
    cls = registry("task").get(task)
    keys = list(cls.settings) if cls is not None else []
    keys = [k for k in keys if k in frame and frame[k].notna().any()]
    if "user" in frame and "user" not in keys and frame["user"].nunique() > 1:
        keys.append("user")
    return keys


def runs_of(frame: pd.DataFrame, main: str) -> pd.DataFrame:
    """One row per job: the mean over its episodes of each numeric column (``main``,
    success, cost, the detection columns, which are per run already) and the first value
    of the others (the job's config)."""
    if main not in frame:
        raise IODAError(f"the results have no {main!r} column to rank by")
    rows = frame.drop(columns=[c for c in ("episode",) if c in frame])
    numeric = [c for c in rows.columns
               if c != "job" and pd.api.types.is_numeric_dtype(rows[c])]
    other = [c for c in rows.columns if c not in numeric and c != "job"]
    grouped = rows.groupby("job", sort=True)
    return grouped[other].first().join(grouped[numeric].mean()).reset_index()


def build(frame: pd.DataFrame, task: str, main: str, *, reps: int = 2000, seed: int = 0,
          extra: tuple[str, ...] = ("flagged_fraction",)) -> tuple[list[Entry], list[str]]:
    """The ranked entries of every detector run under IODA in ``frame`` for ``task``.

    Returns the entries, best first (lowest first where the task's metric is better
    when lower), and the setting columns the strata are made of. ``extra`` columns are
    also averaged per setting (a column the results lack is left out).
    """
    lower = lower_is_better(task)
    rows = frame[(frame["task"] == task) & (frame["condition"] == "ioda")]
    if "error" in rows:
        rows = rows[rows["error"].isna() | (rows["error"].astype(str) == "")]
    runs = runs_of(rows, main)
    keys = _setting_keys(runs, task)
    replicate = REPLICATE if REPLICATE in runs and runs[REPLICATE].notna().any() else "job"
    runs = runs.assign(setting=runs[keys].astype(str).agg(", ".join, axis=1) if keys else "all")
    settings = sorted(runs["setting"].unique())
    detection_cols = [c for c in runs.columns
                      if c.startswith(("auroc_", "tpr_", "fpr_")) or c == "flagged_fraction"]
    entries = []
    for detector, group in runs.groupby("detector", sort=True):
        strata = [group.loc[group["setting"] == s, main].to_numpy(float) for s in settings]
        strata = [s[~np.isnan(s)] for s in strata]
        strata = [s for s in strata if len(s)]
        if not strata:
            continue
        per_seed = group.groupby(replicate)[main].mean()
        success = group.groupby(replicate)["success"].mean() if "success" in group else pd.Series()
        entries.append(Entry(
            detector=str(detector), runs=len(group),
            iqm=stratified_bootstrap_ci(strata, iqm, reps=reps, seed=seed),
            mean=mean_ci(per_seed), success=mean_ci(success),
            detection={c: mean_ci(group.groupby(replicate)[c].mean()) for c in detection_cols},
            cost=float(group[COST].mean()),
            by_setting=_per_setting(group, main, settings, replicate),
            extra={c: _per_setting(group, c, settings, replicate)
                   for c in extra if c in group and group[c].notna().any()},
            strata=strata, lower=lower))
    sign = 1 if lower else -1
    entries.sort(key=lambda e: (sign * e.iqm[0], sign * e.mean[0]))  # ties in IQM: the mean decides
    return entries, keys


def _per_setting(group: pd.DataFrame, column: str, settings: list[str],
                 replicate: str) -> dict[str, tuple[float, float]]:
    return {s: mean_ci(group.loc[group["setting"] == s].groupby(replicate)[column].mean())
            for s in settings if (group["setting"] == s).any()}


def _f(value: float, digits: int = 2) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{value:.{digits}f}"


def _ci(mean_half: tuple[float, float], digits: int = 2) -> str:
    mean, half = mean_half
    if math.isnan(mean):
        return "n/a"
    return _f(mean, digits) if math.isnan(half) else f"{_f(mean, digits)} ± {_f(half, digits)}"


def _labels(entries: list[Entry]) -> list[str]:
    found = {c.split("_", 1)[1] for e in entries for c in e.detection if c.startswith("auroc_")}
    return sorted(found)


def ranking_table(entries: list[Entry], main: str) -> str:
    """Markdown: rank, detector, IQM [CI], mean ± CI, success, AUROC, TPR/FPR, flagged, cost."""
    labels = _labels(entries)
    success = any(not math.isnan(e.success[0]) for e in entries)
    head = (["rank", "detector", "runs", f"{main} IQM [95% CI]", f"{main} mean"]
            + (["success"] if success else [])
            + [f"AUROC {lb}" for lb in labels] + [f"TPR / FPR {lb}" for lb in labels]
            + ["flagged", "ms / step"])
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    for rank, e in enumerate(entries, 1):
        point, low, high = e.iqm
        cells = [str(rank), f"`{e.detector}`", str(e.runs),
                 f"{_f(point)} [{_f(low)}, {_f(high)}]", _ci(e.mean)]
        cells += [_ci(e.success)] if success else []
        cells += [_ci(e.detection.get(f"auroc_{lb}", (math.nan, math.nan))) for lb in labels]
        cells += [f"{_f(e.detection.get(f'tpr_{lb}', (math.nan,))[0])} / "
                  f"{_f(e.detection.get(f'fpr_{lb}', (math.nan,))[0])}" for lb in labels]
        cells += [_f(e.detection.get("flagged_fraction", (math.nan,))[0]), _f(e.cost, 3)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def setting_table(entries: list[Entry], main: str, column: str | None = None) -> str:
    """Markdown: mean ``main`` (or the extra ``column``) ± 95% CI across policy seeds,
    detectors x settings."""
    settings = sorted({s for e in entries for s in e.by_setting})
    lines = ["| detector | " + " | ".join(settings) + " |",
             "| --- | " + " | ".join("---" for _ in settings) + " |"]
    for e in entries:
        values = e.by_setting if column is None else e.extra.get(column, {})
        cells = [_ci(values.get(s, (math.nan, math.nan))) for s in settings]
        lines.append(f"| `{e.detector}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def separations(entries: list[Entry]) -> list[str]:
    """Pairs of detectors whose IQM CIs do not overlap, the better first: ``a > b`` lines
    (``a < b`` where lower is better)."""
    lines = []
    for i, a in enumerate(entries):
        for b in entries[i + 1:]:
            apart = a.iqm[2] < b.iqm[1] if a.lower else a.iqm[1] > b.iqm[2]
            if apart:
                op = "<" if a.lower else ">"
                lines.append(f"`{a.detector}` {op} `{b.detector}` (IQM {_f(a.iqm[0])} "
                             f"[{_f(a.iqm[1])}, {_f(a.iqm[2])}] vs {_f(b.iqm[0])} "
                             f"[{_f(b.iqm[1])}, {_f(b.iqm[2])}])")
    return lines


def explain(entry: Entry, rank: int, entries: list[Entry], label: str = "outside") -> str:
    """One sentence on why ``entry`` ranks where it does, from its measured numbers.

    Its detection numbers against the oracle ``label`` say what kind of detector it is
    (misses the unfamiliar states, over-flags the familiar ones, or neither); the
    setting where it falls furthest below the top entry says where that cost it.
    """
    d = entry.detection
    tpr = d.get(f"tpr_{label}", (math.nan,))[0]
    fpr = d.get(f"fpr_{label}", (math.nan,))[0]
    auroc = d.get(f"auroc_{label}", (math.nan,))[0]
    flagged = d.get("flagged_fraction", (math.nan,))[0]
    parts = [f"**{rank}. `{entry.detector}`** (IQM {_f(entry.iqm[0])}) flags "
             f"{_f(100 * flagged, 0)}% of steps"]
    if not math.isnan(tpr):
        parts.append(f"{_f(100 * tpr, 0)}% of the steps with `{label}` (TPR) and "
                     f"{_f(100 * fpr, 0)}% of the others (FPR), AUROC {_f(auroc)}")
    if not math.isnan(tpr) and tpr < 0.5:
        why = "it misses most unfamiliar states, so the policy acts on them unaltered"
    elif not math.isnan(fpr) and fpr > 0.5:
        why = "it also snaps most familiar states to D (over-flagging)"
    elif not math.isnan(fpr) and fpr > 0.1:
        why = "it catches the unfamiliar states, and snaps some familiar ones too"
    else:
        why = "it catches the unfamiliar states and leaves the familiar ones alone"
    text = "; ".join(parts) + f": {why}"
    top = entries[0]
    shared = [s for s in entry.by_setting if s in top.by_setting]
    sign = -1 if entry.lower else 1  # how much better the top entry is, in either direction
    if entry is not top and shared:
        gap = max(shared, key=lambda s: sign * (top.by_setting[s][0] - entry.by_setting[s][0]))
        if sign * (top.by_setting[gap][0] - entry.by_setting[gap][0]) > 0:
            text += (f". Its largest gap to `{top.detector}`: {gap} "
                     f"({_ci(entry.by_setting[gap])} against {_ci(top.by_setting[gap])})")
        else:
            text += f". It is not behind `{top.detector}` in any setting's mean"
    elif entry.by_setting:
        worst = min(entry.by_setting.items(), key=lambda kv: sign * kv[1][0])[0]
        word = "highest" if entry.lower else "lowest"
        text += f". Its {word} setting: {worst} ({_ci(entry.by_setting[worst])})"
    return text + "."


def plot_profile(entries: list[Entry], path: str | Path, main: str, reps: int = 200,
                 seed: int = 0) -> Path:
    """Performance profiles: the share of runs better than each tau, with 95% bands.

    Better is above tau, or below it where the metric is better when lower; the taus
    span [0, 1] for a score in it, else the range of the runs' values.
    """
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    rng = np.random.default_rng(seed)
    values = np.concatenate([s for e in entries for s in e.strata])
    taus = TAUS if values.min() >= 0 and values.max() <= 1 else np.linspace(values.min(),
                                                                             values.max(), 101)
    lower = bool(entries and entries[0].lower)
    sign = -1.0 if lower else 1.0  # share below tau = share of -value above -tau
    for e in entries:
        profile = performance_profile([sign * s for s in e.strata], sign * taus)
        boots = np.array([performance_profile([sign * s[rng.integers(len(s), size=len(s))]
                                               for s in e.strata], sign * taus)
                          for _ in range(reps)])
        low, high = np.percentile(boots, [2.5, 97.5], axis=0)
        (line,) = ax.plot(taus, profile, lw=1.5, label=e.detector)
        ax.fill_between(taus, low, high, color=line.get_color(), alpha=0.15, lw=0)
    ax.set_xlabel(f"{main} threshold tau")
    ax.set_ylabel(f"share of runs with {main} {'<' if lower else '>'} tau")
    ax.set_title("performance profiles (runs: settings x policy seeds)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def section(frame: pd.DataFrame, task: str, main: str, out_dir: Path, *, image_prefix: str = "",
            heading: str = "###", columns: tuple[str, ...] = ()) -> list[str]:
    """Markdown lines of the leaderboard of ``task`` (and its profile plot in ``out_dir``);
    the share of steps flagged and any ``columns`` get a per-setting table each."""
    extra = ("flagged_fraction", *[c for c in columns if c != "flagged_fraction"])
    entries, keys = build(frame, task, main, extra=extra)
    if len(entries) < 2:
        return []
    picture = plot_profile(entries, Path(out_dir) / f"{task}_profile.png", main)
    where = ", ".join(keys) if keys else "all runs"
    lines = [f"{heading} Leaderboard: detectors under IODA", "",
             f"Ranked by the interquartile mean (IQM) of `{main}`"
             f"{' (lower is better)' if entries[0].lower else ''} over runs (each a setting "
             f"({where}) and a policy seed), with stratified-bootstrap 95% CIs (Agarwal et "
             "al. 2021); the mean is over settings, with a 95% CI across policy seeds. "
             "AUROC, TPR and FPR: the detector's score and flags against each per-step "
             "oracle label (mean across seeds); flagged: share of steps flagged; ms / step: "
             "the IODA step's cost.", "", ranking_table(entries, main), ""]
    if min(len(s) for e in entries for s in e.strata) < 2:
        lines += ["Non-overlapping IQM CIs: not computed; a setting has one run (one policy "
                  "seed), so the bootstrap has nothing to redraw there.", ""]
    else:
        split = separations(entries)
        lines += ["Non-overlapping IQM CIs: " + ("; ".join(split) if split else "none") + ".", ""]
    labels = _labels(entries)
    label = "outside" if "outside" in labels or not labels else labels[0]
    lines += ["Why each ranks where it does:", ""]
    lines += [f"- {explain(e, i, entries, label)}" for i, e in enumerate(entries, 1)] + [""]
    lines += [f"Mean `{main}` per setting (± 95% CI across policy seeds):", "",
              setting_table(entries, main), ""]
    for column in extra:
        if any(column in e.extra for e in entries):
            lines += [f"Mean `{column}` per setting (± 95% CI across policy seeds):", "",
                      setting_table(entries, main, column), ""]
    lines += [f"![performance profiles]({image_prefix}{picture.name})", ""]
    return lines


def main(argv: list[str] | None = None) -> int:
    """Write a docs Leaderboard page from collected results CSVs (several sweeps: one page)."""
    parser = argparse.ArgumentParser(description="Write a Markdown leaderboard page from a "
                                     "collected ioda-report results.csv.")
    parser.add_argument("csv", type=Path, nargs="+",
                        help="results.csv written by ioda-report (several: one page of them all)")
    parser.add_argument("--out", type=Path, default=Path("docs/leaderboard.md"))
    parser.add_argument("--img", type=Path, default=Path("docs/img/leaderboard"),
                        help="folder for the profile plots")
    parser.add_argument("--task", default="nav2d")
    parser.add_argument("--intro", type=Path, default=None,
                        help="Markdown put above the tables (how the results were made)")
    parser.add_argument("--title", default="Leaderboard", help="the page's title")
    parser.add_argument("--columns", nargs="*", default=[],
                        help="result columns to tabulate per setting beside the score and "
                             "the share flagged (e.g. phase_deviation_m)")
    parser.add_argument("--runs", type=Path, default=None,
                        help="also write one row per run (job) here: a small CSV from which "
                             "this page can be rebuilt")
    args = parser.parse_args(argv)
    frames = [pd.read_csv(path) for path in args.csv]
    if len(frames) > 1:  # job numbers restart in each sweep
        frames = [f.assign(job=f"{i}:" + f["job"].astype(str)) for i, f in enumerate(frames)]
    frame = pd.concat(frames, ignore_index=True)
    cls = registry("task")[args.task]
    if args.runs is not None:
        runs = runs_of(frame, cls.main_metric)
        atomic_write(args.runs, lambda f: f.write(runs.to_csv(index=False).encode()))
    args.img.mkdir(parents=True, exist_ok=True)
    prefix = Path(os.path.relpath(args.img, args.out.parent)).as_posix() + "/"
    lines = [f"# {args.title}", ""]
    if args.intro is not None:
        lines += [args.intro.read_text().strip(), ""]
    lines += section(frame, args.task, cls.main_metric, args.img, image_prefix=prefix,
                     heading="##", columns=tuple(args.columns))
    atomic_write(args.out, lambda f: f.write("\n".join(lines).encode()))
    print(f"leaderboard of {frame['job'].nunique()} jobs -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
