"""The entries of a leaderboard: one per detector, ranked by its normalised score.

A *run* is one job (a detector in one setting with one policy seed); its score is the
mean over its episodes. The settings (the task's ``settings``, and the user where a
sweep varies it) are the strata, the policy seeds the runs (Agarwal et al. 2021).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ioda.core.errors import IODAError
from ioda.core.plugins import registry
from ioda.stats import iqm, mean_ci, normalise, stratified_bootstrap_ci, task_mean_ci, task_ranges

REPLICATE = "policy_seed"  # the column naming a run's independently trained policy
COST = "ioda_ms_per_step"
INTERVENTION = "intervention_cost"  # share of steps projected where the oracle says rl was right
Interval = tuple[float, float, float]  # (point, low, high)
MeanCI = tuple[float, float]  # (mean, half-width of its 95% CI)


@dataclass
class Entry:
    """One detector's row of the leaderboard.

    ``score`` is the normalised score with its CI, ``iqm`` the IQM of the raw runs with its
    CI, ``mean`` the raw mean over settings with a CI across policy seeds; ``strata`` holds
    the raw runs of each setting, ``lower`` whether the metric is better when lower.
    """

    detector: str
    runs: int
    score: Interval
    iqm: Interval
    mean: MeanCI
    success: MeanCI
    detection: dict[str, MeanCI]
    cost: float
    intervention: MeanCI | None = None
    by_setting: dict[str, MeanCI] = field(default_factory=dict)
    extra: dict[str, dict[str, MeanCI]] = field(default_factory=dict)
    strata: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    units: dict[str, dict[float, float]] = field(default_factory=dict, repr=False)
    lower: bool = False


@dataclass
class Ranking:
    """The ranked entries (best first) and what they were ranked over."""

    entries: list[Entry]
    keys: list[str]
    settings: list[str]
    ranges: dict[str, tuple[float, float]]
    left_out: list[str]
    replicate: str
    reps: int
    seed: int


def lower_is_better(task: str) -> bool:
    """Whether the task's main metric is better when lower (pour error); False if unknown."""
    cls = registry("task").get(task)
    return bool(cls is not None and cls.lower_is_better)


def setting_keys(frame: pd.DataFrame, task: str) -> list[str]:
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
    of the others (the job's config). A table of runs comes back as it is."""
    if main not in frame:
        raise IODAError(f"the results have no {main!r} column to rank by; columns: "
                        f"{', '.join(map(str, frame.columns))}")
    rows = frame.drop(columns=[c for c in ("episode",) if c in frame])
    numeric = [c for c in rows.columns
               if c != "job" and pd.api.types.is_numeric_dtype(rows[c])]
    other = [c for c in rows.columns if c not in numeric and c != "job"]
    grouped = rows.groupby("job", sort=True)
    return grouped[other].first().join(grouped[numeric].mean()).reset_index()


def _per_setting(group: pd.DataFrame, column: str, settings: list[str],
                 replicate: str) -> dict[str, MeanCI]:
    return {s: mean_ci(group.loc[group["setting"] == s].groupby(replicate)[column].mean())
            for s in settings if (group["setting"] == s).any()}


def rank(frame: pd.DataFrame, task: str, main: str, *, reps: int = 2000, seed: int = 0,
         extra: tuple[str, ...] = ("flagged_fraction",)) -> Ranking:
    """Rank every detector run under IODA in ``frame`` for ``task`` by its normalised score.

    Every run's ``main`` is rescaled within its setting and policy seed, against the
    entries that ran on the same policy there: the worst one's run is 0 and the best one's
    1 ([ioda.stats.rescale][]; the sign flipped first where lower is better). So what a
    policy does to every detector alike (an easy or a hard policy) cancels, and a run says
    where the detector stands among the others on that policy. A detector's score is the
    mean over settings of its mean rescaled run, each setting weighing the same, with a
    stratified-bootstrap CI (policy seeds redrawn within each setting). Without a
    ``policy_seed`` column each job is its own run and is rescaled against the setting's
    means. Ties in the score go to the better raw mean. ``extra`` columns are averaged per
    setting as well (a column the results lack is left out).
    """
    lower = lower_is_better(task)
    rows = frame[(frame["task"] == task) & (frame["condition"] == "ioda")]
    if "error" in rows:
        rows = rows[rows["error"].isna() | (rows["error"].astype(str) == "")]
    runs = runs_of(rows, main)
    keys = setting_keys(runs, task)
    replicate = REPLICATE if REPLICATE in runs and runs[REPLICATE].notna().any() else "job"
    runs = runs.assign(setting=runs[keys].astype(str).agg(", ".join, axis=1) if keys else "all")
    settings = sorted(runs["setting"].unique())
    detection_cols = [c for c in runs.columns
                      if c.startswith(("auroc_", "tpr_", "fpr_")) or c == "flagged_fraction"]
    sign = -1.0 if lower else 1.0
    groups, strata = {}, {}
    for detector, group in runs.groupby("detector", sort=True):
        found = {s: group.loc[group["setting"] == s, main].to_numpy(float) for s in settings}
        found = {s: v[~np.isnan(v)] for s, v in found.items()}
        found = {s: v for s, v in found.items() if len(v)}
        if found:
            groups[str(detector)], strata[str(detector)] = group, found
    signed = {d: {s: sign * v for s, v in found.items()} for d, found in strata.items()}
    ranges = task_ranges(signed) if signed else {}
    if replicate == REPLICATE:  # the entries share their policies: rescale on each one
        scaled, units = _normalise_per_run(
            {d: _replicate_means(g, main, settings, replicate) for d, g in groups.items()}, sign)
    else:
        scaled, units = normalise(signed, ranges), {}
    entries = []
    for detector, group in groups.items():
        mine = [scaled[detector][s] for s in sorted(scaled[detector])]
        score = task_mean_ci(mine, reps=reps, seed=seed) if mine else (np.nan, np.nan, np.nan)
        per_seed = group.groupby(replicate)[main].mean()
        success = group.groupby(replicate)["success"].mean() if "success" in group else pd.Series()
        has_cost = INTERVENTION in group and group[INTERVENTION].notna().any()
        entries.append(Entry(
            detector=detector, runs=len(group), score=score,
            iqm=stratified_bootstrap_ci(list(strata[detector].values()), iqm, reps=reps, seed=seed),
            mean=mean_ci(per_seed), success=mean_ci(success),
            detection={c: mean_ci(group.groupby(replicate)[c].mean()) for c in detection_cols},
            cost=float(group[COST].mean()) if COST in group else np.nan,
            intervention=mean_ci(group.groupby(replicate)[INTERVENTION].mean()) if has_cost else None,
            by_setting=_per_setting(group, main, settings, replicate),
            extra={c: _per_setting(group, c, settings, replicate)
                   for c in (*extra, *([INTERVENTION] if has_cost else []))
                   if c in group and group[c].notna().any()},
            strata=strata[detector], units=units.get(detector, {}), lower=lower))
    entries.sort(key=lambda e: (_last_if_nan(-e.score[0]), _last_if_nan(-sign * e.mean[0]),
                                e.detector))
    left_out = [s for s in settings if s in ranges
                and not any(s in scaled[d] for d in scaled)]
    # Ranges of the raw metric (worst, best), for the page.
    raw = {s: (sign * w, sign * b) for s, (w, b) in ranges.items()}
    return Ranking(entries, keys, settings, raw, left_out, replicate, reps, seed)


def _replicate_means(group: pd.DataFrame, main: str, settings: list[str],
                     replicate: str) -> dict[str, pd.Series]:
    """Per setting, the mean ``main`` of each replicate's runs (several jobs of one policy
    seed, e.g. other episode seeds, are one run)."""
    out = {}
    for s in settings:
        values = group.loc[group["setting"] == s].groupby(replicate)[main].mean().dropna()
        if len(values):
            out[s] = values
    return out


def _normalise_per_run(units: dict[str, dict[str, pd.Series]], sign: float
                       ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict]]:
    """Each run rescaled within its setting *and policy seed*: 0 the worst entry's run on that
    policy, 1 the best one's; a policy on which every entry scores the same is left out.

    Returns ``{entry: {setting: rescaled runs}}`` (runs in replicate order) and
    ``{entry: {setting: {replicate: rescaled run}}}``.
    """
    table = {d: {(s, float(r)): [sign * float(v)] for s, runs in found.items()
                 for r, v in runs.items()} for d, found in units.items()}
    scaled = normalise(table, task_ranges(table))
    by_setting: dict[str, dict[str, dict[float, float]]] = {}
    for d, cells in scaled.items():
        for (s, r), value in sorted(cells.items()):
            by_setting.setdefault(d, {}).setdefault(s, {})[r] = float(value[0])
    arrays = {d: {s: np.array(list(runs.values())) for s, runs in found.items()}
              for d, found in by_setting.items()}
    for d in units:
        arrays.setdefault(d, {})
        by_setting.setdefault(d, {})
    return arrays, by_setting


def _last_if_nan(key: float) -> float:
    """A sort key that puts NaN (an entry without a score or a mean) last."""
    return np.inf if np.isnan(key) else float(key)
