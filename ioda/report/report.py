"""The Markdown report of a collected results table: tables, tests, correlation, plots."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from ioda.core.files import atomic_write, save_figure
from ioda.core.plugins import registry
from ioda.report.leaderboard import REPLICATE
from ioda.report.leaderboard import section as leaderboard_section
from ioda.stats import compare, correlation, format_mean_ci, mean_ci, nested_mean_ci
from ioda.stats.ttest import TOO_SMALL_NOTE


@dataclass(frozen=True)
class TaskMetrics:
    """Which columns carry a task's main metric, its time on task and its overhead."""

    main: str
    time: str
    lower_is_better: bool
    overhead: str = "ioda_ms_per_step"
    deviation: str = "expectation_deviation"
    circular_deviation: str = "nn_expectation_deviation"


def task_metrics(task: str) -> tuple[TaskMetrics, list[str]] | None:
    """A registered task's metrics, and the columns a comparison holds fixed (None if unknown)."""
    cls = registry("task").get(task)
    if cls is None:
        return None
    spec = TaskMetrics(main=cls.main_metric, time=cls.time_metric or "steps",
                       lower_is_better=cls.lower_is_better)
    return spec, [*cls.settings, "user"]


def column_glossary(task: str, frame: pd.DataFrame) -> list[str]:
    """Markdown lines: what each of the task's declared columns ([ioda.Task][]'s ``columns``)
    means, for the columns the results hold (a ``*`` pattern such as ``bin_*_g`` matches)."""
    import fnmatch

    cls = registry("task").get(task)
    held = [(name, text) for name, text in (getattr(cls, "columns", None) or {}).items()
            if fnmatch.filter(frame.columns, name)]
    if not held:
        return []
    return ["<details><summary>What the columns mean</summary>", "",
            "| column | meaning |", "| --- | --- |",
            *[f"| `{name}` | {text} |" for name, text in held], "", "</details>", ""]


def label(row) -> str:
    """A combination's name; detector, metric and search only matter under ioda."""
    if row["condition"] != "ioda":
        return str(row["condition"])
    return f"ioda/{row['detector']}/{row['metric']}/{row['search']}"


def _settings(frame: pd.DataFrame, setting: list[str]):
    keys = [c for c in setting if c in frame and frame[c].notna().any()]
    if not keys:
        yield "all", frame
        return
    for values, group in frame.groupby(keys, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        yield ", ".join(f"{k}={v}" for k, v in zip(keys, values, strict=True)), group


def replicated(frame: pd.DataFrame) -> bool:
    """Whether the rows come from several independently trained policies (policy seeds)."""
    return REPLICATE in frame and frame[REPLICATE].nunique(dropna=True) > 1


def _mean_ci(group: pd.DataFrame, column: str) -> tuple[float, float]:
    """Mean ± 95% CI: across policy seeds (episodes nested inside) when there are several."""
    if replicated(group):
        mean, half, _ = nested_mean_ci(group[column], group[REPLICATE])
        return mean, half
    return mean_ci(group[column])


def combination_table(frame: pd.DataFrame, spec: TaskMetrics) -> str:
    """Markdown table: mean ± 95% CI of main metric, time on task, overhead per combination.

    With several policy seeds, each seed's episodes are averaged first and the CI is
    across seeds.
    """
    columns = [spec.main, *(["success"] if "success" in frame and spec.main != "success" else []),
               spec.time, spec.overhead, spec.deviation]
    lines = ["| combination | trials | seeds | " + " | ".join(columns) + " |",
             "| --- | --- | --- | " + " | ".join("---" for _ in columns) + " |"]
    for name, group in frame.groupby("label", sort=True):
        cells = [format_mean_ci(*_mean_ci(group, c)) if c in group else "n/a" for c in columns]
        seeds = group[REPLICATE].nunique() if REPLICATE in group else 1
        lines.append(f"| {name} | {len(group)} | {seeds} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _units(group: pd.DataFrame, column: str) -> pd.Series:
    """The independent units of a test: per-seed means when there are several seeds."""
    if replicated(group):
        return group.groupby(REPLICATE)[column].mean()
    return group[column]


def comparison_table(frame: pd.DataFrame, spec: TaskMetrics) -> str:
    """Markdown table of every pair of combinations: t-test p-value and JZS BF10.

    With several policy seeds the test compares per-seed means (n = seeds), not episodes.
    """
    lines = [f"| A | B | mean {spec.main} A | mean B | t | p | BF10 |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    groups = dict(tuple(frame.groupby("label", sort=True)))
    small = []
    for a, b in itertools.combinations(groups, 2):
        c = compare(_units(groups[a], spec.main), _units(groups[b], spec.main))
        lines.append(f"| {a} | {b} | {c.mean_a:.3g} | {c.mean_b:.3g} | {c.t:.3g} | "
                     f"{c.p:.3g} | {c.bf10:.3g} |")
        if c.too_small:
            small.append(f"{a} against {b} (n = {c.n_a} and {c.n_b})")
    if small:
        lines += ["", f"Too few units ({TOO_SMALL_NOTE}): " + "; ".join(small) + "."]
    return "\n".join(lines)


def bar_plot(frame: pd.DataFrame, column: str, title: str, path: Path) -> None:
    """Mean with 95% CI error bars of ``column`` per combination, one horizontal bar each."""
    names = sorted(frame["label"].unique())
    stats_ = [mean_ci(frame.loc[frame["label"] == n, column]) for n in names]
    fig = Figure(figsize=(6.5, 1.2 + 0.28 * len(names)))
    ax = fig.subplots()
    ax.barh(range(len(names)), [m for m, _ in stats_],
            xerr=[0 if math.isnan(h) else h for _, h in stats_], capsize=3, color="#4c72b0")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel(column)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


def scatter_plot(frame: pd.DataFrame, spec: TaskMetrics, title: str, path: Path) -> None:
    """Expectation deviation against the main metric, one point per trial (the paper's Fig. 6)."""
    fig = Figure(figsize=(4.5, 3.2))
    ax = fig.subplots()
    for name, group in frame.groupby("label", sort=True):
        ax.scatter(group[spec.deviation], group[spec.main], s=10, alpha=0.6, label=name)
    ax.set_xlabel("expectation deviation d(W(s), s')")
    ax.set_ylabel(spec.main)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, path)


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text).strip("_")


def write_report(frame: pd.DataFrame, out_dir: str | Path,
                 figures: dict[str, list[Path]] | None = None,
                 skipped: list[str] | None = None) -> Path:
    """Write ``report.md`` and its pictures into ``out_dir`` from the collected ``frame``.

    ``figures`` maps a task to pictures already drawn into ``out_dir`` (its trajectory
    plots, which need the job folders, not just the CSV); ``skipped`` lists the job
    folders left out as unreadable, with the reason.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    across = ("across policy seeds (each seed's episodes averaged first)" if replicated(frame)
              else "across episodes")
    parts = ["# ioda report", "",
             f"{len(frame)} rows from {frame['job'].nunique()} job(s). Means with 95% "
             f"confidence intervals {across}; independent-samples t-tests with JZS Bayes "
             "factors (Cauchy prior, r = 1/sqrt(2)), as in the paper.", ""]
    if skipped:
        parts += ["## Unreadable jobs (left out)", "", *[f"- {line}" for line in skipped], ""]
    if "error" in frame:
        failed = frame[frame["error"].notna() & (frame["error"].astype(str) != "")]
        if len(failed):
            parts += ["## Failed jobs and trials", "", "| job | error |", "| --- | --- |"]
            parts += [f"| {r.job} | {str(r.error).splitlines()[0]} |" for r in failed.itertuples()]
            parts.append("")
    ok = frame
    if "error" in frame:
        ok = frame[frame["error"].isna() | (frame["error"].astype(str) == "")]
    for task, task_frame in ok.groupby("task", sort=True):
        known = task_metrics(task)
        if known is None or known[0].main not in task_frame:
            parts += [f"## {task}", "", "no registered task with this name (or its main metric "
                      "is missing from the results)", ""]
            continue
        spec, held_fixed = known
        task_frame = task_frame.assign(label=task_frame.apply(label, axis=1))
        parts += [f"## {task}", ""]
        for picture in (figures or {}).get(task, []):
            parts += [f"![{task}: {Path(picture).stem}]({Path(picture).name})", ""]
        parts += leaderboard_section(task_frame, task, spec.main, out)
        parts += column_glossary(task, task_frame)
        for setting, group in _settings(task_frame, held_fixed):
            slug = _slug(f"{task}_{setting}")
            parts += [f"### {setting}", "", combination_table(group, spec), ""]
            if group["label"].nunique() > 1:
                parts += ["Between combinations (on " + spec.main + "):", "",
                          comparison_table(group, spec), ""]
            if spec.deviation in group:
                r, p, n = correlation(group[spec.deviation], group[spec.main])
                parts += [f"Correlation of expectation deviation with {spec.main} (H3): "
                          f"Pearson r = {r:.3g}, p = {p:.3g}, n = {n}."]
                if spec.circular_deviation in group:
                    r, p, n = correlation(group[spec.circular_deviation], group[spec.main])
                    parts += [f"With the nearest-neighbour W that IODA projects with "
                              f"(circular): r = {r:.3g}, p = {p:.3g}, n = {n}."]
                parts.append("")
                scatter_plot(group, spec, setting, out / f"{slug}_h3.png")
                parts += [f"![H3 {setting}]({slug}_h3.png)", ""]
            for column in (spec.main, spec.time):
                if column in group:
                    bar_plot(group, column, f"{task}: {setting}", out / f"{slug}_{column}.png")
                    parts += [f"![{column} {setting}]({slug}_{column}.png)", ""]
    path = out / "report.md"
    text = "\n".join(parts)
    return atomic_write(path, lambda f: f.write(text.encode()))
