"""The report of a user-study folder (``ioda-play +study=...``): the paper's Figs. 3, 4 and 6.

``ioda-report STUDY_DIR`` comes here when the folder holds ``study.json``. Every
condition a participant completed is a job folder with one row (the task's columns, the
answers as ``q_<id>``, the ``participant`` and the ``position`` in their order). The
report, with the statistics of the paper ([ioda.stats][]: means with 95%
confidence intervals, independent-samples t-tests with JZS Bayes factors, Pearson's r):

* ``likert.png`` (Fig. 3): each question's answers per condition;
* ``performance.png`` (Fig. 4): the task's main metric (pour error) with 95% CIs and the
  time on task with standard deviations, per condition;
* ``correlation.png`` (Fig. 6): each question's answer against the main metric, one point
  per participant and condition, with Pearson's r;
* tables of the same, and the orders and positions that ran (the counterbalancing).
"""

from __future__ import annotations

import io
import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, read_json, save_figure
from ioda.core.plugins import registry
from ioda.core.results import STUDY_JSON, collect
from ioda.stats import compare, correlation, format_mean_ci, format_value, mean_ci
from ioda.stats.ttest import TOO_SMALL_NOTE

COLOURS = {"rl": "#c44e52", "stop": "#dd8452", "ioda": "#4c72b0"}


def is_study(root: str | Path) -> bool:
    """Whether ``root`` is a study folder (it holds ``study.json``)."""
    return (Path(root) / STUDY_JSON).is_file()


def per_condition(frame: pd.DataFrame, column: str, conditions: list[str]) -> str:
    """Markdown: n, mean ± 95% CI and SD of ``column`` per condition."""
    lines = ["| condition | n | mean ± 95% CI | SD |", "| --- | --- | --- | --- |"]
    for c in conditions:
        values = frame.loc[frame["condition"] == c, column].astype(float)
        sd = values.std(ddof=1) if values.notna().sum() > 1 else float("nan")
        lines.append(f"| {c} | {values.notna().sum()} | {format_mean_ci(*mean_ci(values))} | "
                     f"{format_value(sd)} |")
    return "\n".join(lines)


def between(frame: pd.DataFrame, column: str, conditions: list[str]) -> str:
    """Markdown: every pair of conditions compared on ``column`` (t-test, p, JZS BF10)."""
    lines = ["| A | B | mean A | mean B | t | p | BF10 |", "| --- | --- | --- | --- | --- | --- | --- |"]
    small = []
    for a, b in itertools.combinations(conditions, 2):
        r = compare(frame.loc[frame["condition"] == a, column], frame.loc[frame["condition"] == b, column])
        cells = [format_value(v) for v in (r.mean_a, r.mean_b, r.t, r.p, r.bf10)]
        lines.append(f"| {a} | {b} | " + " | ".join(cells) + " |")
        if r.too_small:
            small.append(f"{a} against {b} (n = {r.n_a} and {r.n_b})")
    if small:
        lines += ["", f"Too few units ({TOO_SMALL_NOTE}): " + "; ".join(small) + "."]
    return "\n".join(lines)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    save_figure(fig, path)
    return path


def likert_plot(frame: pd.DataFrame, questions: list[dict], conditions: list[str], scale: int,
                path: Path) -> Path:
    """Fig. 3: mean answer with 95% CI per condition, one group of bars per question."""
    fig = Figure(figsize=(1.8 + 1.6 * len(questions), 3.2))
    ax = fig.subplots()
    width = 0.8 / len(conditions)
    for k, c in enumerate(conditions):
        stats_ = [mean_ci(frame.loc[frame["condition"] == c, f"q_{q['id']}"]) for q in questions]
        x = np.arange(len(questions)) + (k - (len(conditions) - 1) / 2) * width
        ax.bar(x, [m for m, _ in stats_], width, yerr=[0 if math.isnan(h) else h for _, h in stats_],
               capsize=3, label=c, color=COLOURS.get(c))
    ax.set_xticks(range(len(questions)), [q["id"] for q in questions])
    ax.set_ylim(0, scale + 0.5)
    ax.set_yticks(range(1, scale + 1))
    ax.set_ylabel(f"answer (1-{scale})")
    ax.set_title("Post-condition questions (Fig. 3)", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, path)


def performance_plot(frame: pd.DataFrame, main: str, time: str, conditions: list[str],
                     path: Path) -> Path:
    """Fig. 4: the main metric (mean, 95% CI) and the time on task (mean, SD) per condition."""
    fig = Figure(figsize=(4.5, 4.6))
    axes = fig.subplots(2, 1)
    colours = [COLOURS.get(c, "#777777") for c in conditions]
    main_stats = [mean_ci(frame.loc[frame["condition"] == c, main]) for c in conditions]
    axes[0].bar(conditions, [m for m, _ in main_stats], color=colours, capsize=3,
                yerr=[0 if math.isnan(h) else h for _, h in main_stats])
    axes[0].set_ylabel(main)
    axes[0].set_title(f"{main} (mean, 95% CI)", fontsize=9)
    times = [frame.loc[frame["condition"] == c, time].astype(float) for c in conditions]
    axes[1].bar(conditions, [t.mean() for t in times], color=colours, capsize=3,
                yerr=[0 if len(t) < 2 else t.std(ddof=1) for t in times])
    axes[1].set_ylabel(time)
    axes[1].set_title(f"{time} (mean, SD)", fontsize=9)
    return _save(fig, path)


def correlation_plot(frame: pd.DataFrame, questions: list[dict], main: str, conditions: list[str],
                     path: Path) -> Path:
    """Fig. 6: each answer against the main metric, one point per participant and condition."""
    fig = Figure(figsize=(4.5, 2.8 * len(questions)))
    axes = fig.subplots(len(questions), 1, squeeze=False)
    rng = np.random.default_rng(0)
    for ax, q in zip(axes[:, 0], questions, strict=True):
        column = f"q_{q['id']}"
        for c in conditions:
            part = frame[frame["condition"] == c]
            jitter = rng.uniform(-0.12, 0.12, len(part))  # answers are integers: spread the dots
            ax.scatter(part[column] + jitter, part[main], s=18, alpha=0.75, label=c, color=COLOURS.get(c))
        r, p, n = correlation(frame[column], frame[main])
        x, y = frame[column].astype(float), frame[main].astype(float)
        keep = x.notna() & y.notna()
        if math.isfinite(r):
            slope, intercept = np.polyfit(x[keep], y[keep], 1)
            xs = np.array([x[keep].min(), x[keep].max()])
            ax.plot(xs, slope * xs + intercept, color="#333333", lw=1)
        ax.set_xlabel(f"{q['id']} (answer)")
        ax.set_ylabel(main)
        ax.set_title(f"{q['id']} vs {main}: r = {format_value(r)}, p = {format_value(p)}, n = {n}",
                     fontsize=9)
        ax.legend(fontsize=7)
    return _save(fig, path)


def write_study_report(root: str | Path, out_dir: str | Path | None = None) -> Path:
    """Write ``report.md``, ``results.csv`` and the figures of the study folder ``root``."""
    root = Path(root)
    out = Path(out_dir) if out_dir is not None else root / "report"
    try:
        document = read_json(root / STUDY_JSON)
        protocol = document["protocol"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise IODAError(f"{str(root / STUDY_JSON)!r} is not a study record ioda writes: {exc}") from exc
    skipped: list[str] = []
    frame = collect(root, skipped)
    if "participant" not in frame:
        raise IODAError(f"{root} holds no finished condition of any participant yet")
    frame = frame[frame["participant"].notna()].copy()
    task = registry("task").get(protocol["task"])
    if task is None:
        raise IODAError(f"the study's task {protocol['task']!r} is not registered; registered: "
                        f"{', '.join(registry('task'))}")
    main, time = task.main_metric, task.time_metric or "steps"
    conditions = [c for c in protocol["conditions"] if c in set(frame["condition"])]
    questions, scale = protocol["questions"]["items"], int(protocol["questions"]["scale"])
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False)
    atomic_write(out / "results.csv", lambda f: f.write(buffer.getvalue().encode()))
    people = frame.groupby("participant")
    parts = [f"# Study report: {protocol['name']}", "",
             f"{people.ngroups} participant(s), {len(frame)} completed condition(s) of task "
             f"{protocol['task']}; conditions {', '.join(protocol['conditions'])} in "
             f"{protocol['order']} order. Means with 95% confidence intervals; independent-samples "
             "t-tests with JZS Bayes factors (Cauchy prior, r = 1/sqrt(2)), as in the paper.", ""]
    if skipped:
        parts += ["## Unreadable jobs (left out)", "", *[f"- {line}" for line in skipped], ""]
    parts += ["## Participants and orders", "", "| participant | order | completed |", "| --- | --- | --- |"]
    for p, group in people:
        parts.append(f"| {int(p)} | {group['order'].iloc[0]} | "
                     f"{', '.join(group.sort_values('position')['condition'])} |")
    positions = pd.crosstab(frame["condition"], frame["position"])
    parts += ["", "Conditions per position (counterbalancing):", "",
              "| condition | " + " | ".join(f"position {int(c)}" for c in positions.columns) + " |",
              "| --- |" + " --- |" * len(positions.columns)]
    parts += [f"| {c} | " + " | ".join(str(v) for v in positions.loc[c]) + " |" for c in positions.index]
    parts += ["", "## Post-condition questions (Fig. 3)", ""]
    likert_plot(frame, questions, conditions, scale, out / "likert.png")
    parts += ["![Likert answers per condition](likert.png)", ""]
    for q in questions:
        column = f"q_{q['id']}"
        parts += [f"### {q['id']}: {q['text']}", f"1 = {q.get('low', '')}, {scale} = {q.get('high', '')}",
                  "", per_condition(frame, column, conditions), "", between(frame, column, conditions), ""]
    parts += ["## Task performance (Fig. 4)", ""]
    performance_plot(frame, main, time, conditions, out / "performance.png")
    parts += ["![performance per condition](performance.png)", ""]
    for column in (main, time):
        parts += [f"### {column}", "", per_condition(frame, column, conditions), "",
                  between(frame, column, conditions), ""]
    parts += ["## Expectation and performance (Fig. 6)", ""]
    correlation_plot(frame, questions, main, conditions, out / "correlation.png")
    parts += ["![answers against performance](correlation.png)", "",
              "| question | Pearson r with " + main + " | p | n |", "| --- | --- | --- | --- |"]
    for q in questions:
        r, p, n = correlation(frame[f"q_{q['id']}"], frame[main])
        parts.append(f"| {q['id']} | {format_value(r)} | {format_value(p)} | {n} |")
    parts += ["", f"### {main} by position in the order", "", "| position | n | mean ± 95% CI |",
              "| --- | --- | --- |"]
    for position, group in frame.groupby("position"):
        parts.append(f"| {int(position)} | {len(group)} | {format_mean_ci(*mean_ci(group[main]))} |")
    text = "\n".join(parts) + "\n"
    return atomic_write(out / "report.md", lambda f: f.write(text.encode()))
