"""The leaderboard's Markdown, rendered from its JSON document alone
([ioda.report.leaderboard.document][])."""

from __future__ import annotations

import math
from typing import Any

from ioda.stats import format_mean_ci, format_value

NAN_CI = {"mean": math.nan, "half": math.nan}


def _num(value: float | None, digits: int = 2) -> str:
    return format_value(math.nan if value is None else value, f".{digits}f")


def _ci(value: dict | None, digits: int = 2) -> str:
    value = value or NAN_CI
    mean, half = (math.nan if v is None else v for v in (value["mean"], value["half"]))
    return format_mean_ci(mean, half, f".{digits}f", f".{digits}f")


def _interval(value: dict) -> str:
    return f"{_num(value['point'])} [{_num(value['low'])}, {_num(value['high'])}]"


def _mean(value: dict | None) -> float:
    return math.nan if not value or value["mean"] is None else value["mean"]


def _where(document: dict) -> str:
    return ", ".join(document["setting_keys"]) or "all runs"


def ranking_table(document: dict) -> str:
    """Rank, detector, runs, score [CI], mean, success, flagged, costs."""
    entries, main = document["entries"], document["metric"]
    success = any(not math.isnan(_mean(e["success"])) for e in entries)
    intervention = any(e["intervention_cost"] is not None for e in entries)
    head = (["rank", "detector", "runs", "score [95% CI]", f"{main} mean"]
            + (["success"] if success else []) + ["flagged"]
            + (["intervention cost"] if intervention else []) + ["ms / step"])
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    for e in entries:
        cells = [str(e["rank"]), f"`{e['detector']}`", str(e["runs"]), _interval(e["score"]),
                 _ci(e["mean"])]
        cells += [_ci(e["success"])] if success else []
        cells += [_num(_mean(e["detection"].get("flagged_fraction")))]
        cells += [_ci(e["intervention_cost"])] if intervention else []
        cells += [_num(e["ms_per_step"], 3)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def detection_table(document: dict) -> str:
    """Detector, AUROC and TPR / FPR against each oracle label, and the raw metric's IQM."""
    labels, main = document["labels"], document["metric"]
    head = (["detector"] + [f"AUROC {lb}" for lb in labels]
            + [f"TPR / FPR {lb}" for lb in labels] + [f"{main} IQM [95% CI]"])
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    for e in document["entries"]:
        d = e["detection"]
        cells = [f"`{e['detector']}`"] + [_ci(d.get(f"auroc_{lb}")) for lb in labels]
        cells += [f"{_num(_mean(d.get(f'tpr_{lb}')))} / {_num(_mean(d.get(f'fpr_{lb}')))}"
                  for lb in labels]
        lines.append("| " + " | ".join(cells + [_interval(e["iqm"])]) + " |")
    return "\n".join(lines)


WIDEST = 5
"""Settings per table, and entries up to which P(improvement) is a matrix: a page stays
readable on a laptop's screen, never wider than it."""


def setting_table(document: dict, column: str | None = None) -> str:
    """Mean ``metric`` (or the per-setting ``column``) ± 95% CI, detectors x settings, in
    tables of at most [WIDEST][ioda.report.leaderboard.markdown.WIDEST] settings each."""
    tables = []
    for start in range(0, len(document["settings"]), WIDEST):
        settings = document["settings"][start:start + WIDEST]
        lines = ["| detector | " + " | ".join(settings) + " |",
                 "| --- | " + " | ".join("---" for _ in settings) + " |"]
        for e in document["entries"]:
            values = e["by_setting"] if column is None else e["per_setting"].get(column, {})
            lines.append(f"| `{e['detector']}` | "
                         + " | ".join(_ci(values.get(s)) for s in settings) + " |")
        tables.append("\n".join(lines))
    return "\n\n".join(tables)


def next_improvement_table(document: dict) -> str:
    """P(each detector better than the next one down) with its CI: the matrix's diagonal."""
    p = {(i["x"], i["y"]): i for i in document["improvement"]}
    names = [e["detector"] for e in document["entries"]]
    lines = ["| detector | next one down | P(better) [95% CI] |", "| --- | --- | --- |"]
    for x, y in zip(names, names[1:], strict=False):
        item = p.get((x, y))
        if item is not None and item["point"] is not None:
            text = f"{_num(item['point'])} [{_num(item['low'])}, {_num(item['high'])}]"
            lines.append(f"| `{x}` | `{y}` | {text} |")
    return "\n".join(lines)


def separation_text(document: dict) -> str:
    """The pairs whose score CIs do not overlap, grouped by the better one."""
    if document["separations"] is None:
        return ("Non-overlapping score CIs: not computed; a setting has one run (one policy "
                "seed), so the bootstrap has nothing to redraw there.")
    below: dict[str, list[str]] = {}
    for pair in document["separations"]:
        below.setdefault(pair["better"], []).append(f"`{pair['worse']}`")
    groups = [f"`{a}` > {', '.join(b)}" for a, b in below.items()]
    return "Non-overlapping score CIs: " + ("; ".join(groups) if groups else "none") + "."


def paired_text(document: dict) -> str:
    """The pairs whose paired difference CI lies above 0, and those whose does not."""
    pairs = document.get("paired")
    if pairs is None:
        return ""
    split = [p for p in pairs if not p["separated"]]
    lines = ["Paired differences (the score of the upper detector minus the lower one's on the "
             "policies both ran on, policy seeds redrawn jointly for both, "
             "`ioda.stats.paired`): every pair not listed here is "
             "separated (CI above 0)" + (":" if split else "; all pairs are."), ""]
    lines += [f"- `{p['better']}` - `{p['worse']}`: {_interval(p)}" for p in split]
    return "\n".join(lines)


def improvement_table(document: dict) -> str:
    """P(row better than column) for every pair; bold where its CI excludes 0.5."""
    names = [e["detector"] for e in document["entries"]]
    p = {(i["x"], i["y"]): i for i in document["improvement"]}
    lines = ["| P(row better than column) | " + " | ".join(f"`{n}`" for n in names) + " |",
             "| --- | " + " | ".join("---" for _ in names) + " |"]
    for x in names:
        cells = []
        for y in names:
            if (x, y) in p:
                item, flip = p[(x, y)], False
            elif (y, x) in p:
                item, flip = p[(y, x)], True
            else:
                cells.append("")
                continue
            point, low, high = (math.nan if item[k] is None else item[k]
                                for k in ("point", "low", "high"))
            if flip:
                point, low, high = 1 - point, 1 - high, 1 - low
            text = _num(point)
            cells.append(f"**{text}**" if low > 0.5 or high < 0.5 else text)
        lines.append(f"| `{x}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def explain(entry: dict, document: dict, label: str = "outside") -> str:
    """One sentence on why ``entry`` ranks where it does, from its measured numbers.

    Its detection numbers against the oracle ``label`` say what kind of detector it is
    (misses the unfamiliar states, over-flags the familiar ones, or neither); the
    setting where it falls furthest below the top entry says where that cost it.
    """
    d = entry["detection"]
    tpr, fpr = _mean(d.get(f"tpr_{label}")), _mean(d.get(f"fpr_{label}"))
    auroc, flagged = _mean(d.get(f"auroc_{label}")), _mean(d.get("flagged_fraction"))
    parts = [f"**{entry['rank']}. `{entry['detector']}`** (score {_num(entry['score']['point'])})"
             f" flags {_num(100 * flagged, 0)}% of steps"]
    if not math.isnan(tpr):
        parts.append(f"{_num(100 * tpr, 0)}% of the steps with `{label}` (TPR) and "
                     f"{_num(100 * fpr, 0)}% of the others (FPR), AUROC {_num(auroc)}")
    if not math.isnan(tpr) and tpr < 0.5:
        why = "it misses most unfamiliar states, so the policy acts on them unaltered"
    elif not math.isnan(fpr) and fpr > 0.5:
        why = "it also snaps most familiar states to D (over-flagging)"
    elif not math.isnan(fpr) and fpr > 0.1:
        why = "it catches the unfamiliar states, and snaps some familiar ones too"
    else:
        why = "it catches the unfamiliar states and leaves the familiar ones alone"
    text = "; ".join(parts) + f": {why}"
    if entry.get("intervention_cost") is not None:
        text += (f"; {_num(100 * _mean(entry['intervention_cost']), 0)}% of its steps are "
                 "projected where the unaltered policy was right")
    top, mine = document["entries"][0], entry["by_setting"]
    sign = -1 if document["lower_is_better"] else 1  # how much better the top one is
    shared = [s for s in mine if s in top["by_setting"]]
    if entry["rank"] != 1 and shared:
        gap = max(shared, key=lambda s: sign * (_mean(top["by_setting"][s]) - _mean(mine[s])))
        if sign * (_mean(top["by_setting"][gap]) - _mean(mine[gap])) > 0:
            text += (f". Its largest gap to `{top['detector']}`: {gap} "
                     f"({_ci(mine[gap])} against {_ci(top['by_setting'][gap])})")
        else:
            text += f". It is not behind `{top['detector']}` in any setting's mean"
    elif mine:
        worst = min(mine, key=lambda s: sign * _mean(mine[s]))
        word = "highest" if document["lower_is_better"] else "lowest"
        text += f". Its {word} setting: {worst} ({_ci(mine[worst])})"
    return text + "."


def method_text(document: dict) -> str:
    """How the entries are ranked, and why the IQM beside the score is not the ranking."""
    main, lower = document["metric"], document["lower_is_better"]
    left = "; ".join(f"`{s}`" for s in document["left_out"])
    cost = any(e["intervention_cost"] is not None for e in document["entries"])
    most = max((e["settings_counted"] for e in document["entries"]), default=0)
    missing = ", ".join(f"`{e['detector']}` {e['settings_counted']} of {most}"
                        for e in document["entries"] if e["settings_counted"] < most)
    per_run = document.get("rescaled_per_run", False)
    rescaled = ("every run's `{main}` is rescaled within its setting and policy seed, against "
                "the detectors that ran on the same policy there: the worst one's run is 0 and "
                "the best one's 1" if per_run else
                "every run's `{main}` is rescaled so that the worst detector's mean there is 0 "
                "and the best one's 1").format(main=main)
    return (
        f"Ranked by the **score**: in each setting ({_where(document)}) {rescaled}"
        f"{' (lower is better: the lowest is 1)' if lower else ''}, and the score is the "
        "mean over settings of a detector's mean rescaled run: every setting weighs the same"
        + (", and what a policy does to every detector alike (an easy or a hard policy) "
           "cancels. " if per_run else ". ")
        + "Its 95% CI is a stratified bootstrap (policy seeds redrawn within each setting; "
        "Agarwal et al. 2021); a run is one policy seed in one setting. "
        + (f"Settings in which every detector has the same mean tell them nothing apart and "
           f"are left out: {left}. " if left else "")
        + (f"Not every detector ran in every setting: {missing}; a score is over the settings "
           "a detector ran in. " if missing else "")
        + f"Beside it: the IQM of the raw `{main}` runs, and their mean over settings with a "
        "95% CI across policy seeds. The IQM is not the ranking: it cuts a quarter of all "
        "runs from each end, so a setting whose runs all lie at one end (the hardest one, or "
        "the one where flagging familiar states costs) drops out of it whole. AUROC, TPR and "
        "FPR: the detector's score and flags against each per-step oracle label (mean across "
        "seeds); flagged: the share of steps flagged; "
        + ("intervention cost: the share of steps projected where the task's oracle says the "
           "unaltered policy was right; " if cost else "")
        + "ms / step: the IODA step's cost.")


def lead_time_table(document: dict) -> str:
    """Detection lead time per detector ([ioda.report.leaderboard.lead][])."""
    lines = ["| detector | jobs | failing episodes | flagged in time | lead (steps) |",
             "| --- | ---: | ---: | --- | --- |"]
    for e in document["lead_time"]:
        lines.append(f"| {e['detector']} | {e['jobs']} | {e['failures']} | {_ci(e['detected'])} "
                     f"| {_ci(e['steps'], 1)} |")
    return "\n".join(lines)


def render(document: dict[str, Any], heading: str = "##") -> str:
    """The leaderboard section of a page, from its JSON ``document`` alone."""
    if len(document["entries"]) < 2:
        return ""
    main = document["metric"]
    labels = document["labels"]
    label = "outside" if "outside" in labels or not labels else labels[0]
    images = document.get("images", {})
    matrix = len(document["entries"]) <= WIDEST
    lines = [f"{heading} Leaderboard: detectors under IODA", "", method_text(document), "",
             ranking_table(document), "", separation_text(document), "",
             paired_text(document), "",
             "The detectors against the per-step oracle labels, and the IQM of the raw "
             f"`{main}` runs:", "", detection_table(document), "",
             f"Probability of improvement (Agarwal et al. 2021): the chance that a run of the "
             f"row's detector has a better `{main}` than a run of the column's in the same "
             "setting (ties count half), averaged over the settings the score counts"
             + ("; bold: its 95% stratified-bootstrap CI excludes 0.5" if matrix else
                ", for each detector against the next one down (every pair is in the picture "
                "below)") + ". Every CI is in the JSON.", "",
             improvement_table(document) if matrix else next_improvement_table(document), ""]
    if "improvement" in images:
        lines += [f"![probability of improvement]({images['improvement']})", ""]
    if document.get("lead_time"):
        lines += [f"{heading}# Detection lead time", "",
                  "Each detector watched the unaltered policy (`condition=rl monitor=true`: the "
                  "same episodes for every detector) and flagged without acting. On the "
                  "episodes that failed: the share flagged at or before the failure step, and "
                  "the mean number of steps from the first flag to the failure over those "
                  "(± 95% CI across policy seeds; [ioda.core.lead_time][]). A detector that "
                  "flags every step (`always`) flags every failure at the episode's first "
                  "step: read the lead time beside the false alarms of the detection table "
                  "above.", "",
                  lead_time_table(document), ""]
    lines += ["Why each ranks where it does:", ""]
    lines += [f"- {explain(e, document, label)}" for e in document["entries"]] + [""]
    lines += [f"Mean `{main}` per setting (± 95% CI across policy seeds):", "",
              setting_table(document), ""]
    for column in document["columns"]:
        lines += [f"Mean `{column}` per setting (± 95% CI across policy seeds):", "",
                  setting_table(document, column), ""]
    if "profile" in images:
        lines += [f"![performance profiles]({images['profile']})", ""]
    return "\n".join(lines)
