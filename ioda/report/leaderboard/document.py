"""The machine-readable leaderboard: a JSON document of the ranking, from which the page is
rendered.

Every number of the page is in it: each entry's rank, normalised score and its CI, the
IQM and mean of the raw metric, success, the detection numbers (AUROC, TPR, FPR, the
share flagged), the intervention cost where the runs carry it, the IODA step's cost, the
per-setting means, the pairs whose score CIs do not overlap, every pair's paired
difference on the policies both ran on, and the probability of improvement between every
pair. NaN is written as ``null``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ioda.core.errors import IODAError
from ioda.core.files import atomic_write
from ioda.report.leaderboard.entries import REPLICATE, Entry, Ranking
from ioda.stats import probability_of_improvement_ci
from ioda.stats.paired import paired_difference_ci

FORMAT = "ioda-leaderboard/1"
CONFIDENCE = 0.95


def _interval(value: tuple[float, float, float]) -> dict[str, float]:
    return {"point": value[0], "low": value[1], "high": value[2]}


def _mean_ci(value: tuple[float, float] | None) -> dict[str, float] | None:
    return None if value is None else {"mean": value[0], "half": value[1]}


def _entry(rank: int, e: Entry, counted: list[str]) -> dict[str, Any]:
    return {
        "rank": rank, "detector": e.detector, "runs": e.runs,
        "settings_counted": sum(s in e.strata for s in counted), "score": _interval(e.score),
        "iqm": _interval(e.iqm), "mean": _mean_ci(e.mean), "success": _mean_ci(e.success),
        "detection": {k: _mean_ci(v) for k, v in e.detection.items()},
        "intervention_cost": _mean_ci(e.intervention), "ms_per_step": e.cost,
        "by_setting": {s: _mean_ci(v) for s, v in e.by_setting.items()},
        "per_setting": {c: {s: _mean_ci(v) for s, v in table.items()}
                        for c, table in e.extra.items()},
    }


def one_run_per_setting(ranking: Ranking) -> bool:
    """Whether some setting has a single run: the bootstrap has nothing to redraw there."""
    return any(len(v) < 2 for e in ranking.entries for v in e.strata.values())


def counted_settings(ranking: Ranking) -> list[str]:
    """The settings the score counts: those in which the entries' means differ."""
    return [s for s in ranking.settings if s in ranking.ranges and s not in ranking.left_out]


def separations(ranking: Ranking) -> list[dict[str, str]]:
    """The pairs, better first, whose score CIs do not overlap (touching CIs do not count)."""
    pairs = []
    for i, a in enumerate(ranking.entries):
        for b in ranking.entries[i + 1:]:
            if a.score[1] > b.score[2]:
                pairs.append({"better": a.detector, "worse": b.detector})
    return pairs


def paired(ranking: Ranking, confidence: float = CONFIDENCE) -> list[dict[str, Any]] | None:
    """Every pair's difference in the score on the policies both ran on, X ranked above Y,
    with its paired CI ([ioda.stats.paired][]): ``separated`` when the CI lies above 0.

    None when the runs are not rescaled per policy seed (no ``policy_seed``: nothing pairs).
    """
    if not any(e.units for e in ranking.entries) or one_run_per_setting(ranking):
        return None
    out = []
    for i, a in enumerate(ranking.entries):
        for b in ranking.entries[i + 1:]:
            shared = [s for s in sorted(a.units) if s in b.units
                      and set(a.units[s]) & set(b.units[s])]
            x = [[a.units[s][r] for r in sorted(set(a.units[s]) & set(b.units[s]))] for s in shared]
            y = [[b.units[s][r] for r in sorted(set(a.units[s]) & set(b.units[s]))] for s in shared]
            d = (paired_difference_ci(x, y, reps=ranking.reps, confidence=confidence,
                                      seed=ranking.seed) if shared else (math.nan,) * 3)
            out.append({"better": a.detector, "worse": b.detector, **_interval(d),
                        "separated": bool(d[1] > 0), "settings": len(shared)})
    return out


def improvements(ranking: Ranking, confidence: float = CONFIDENCE) -> list[dict[str, Any]]:
    """``P(X better than Y)`` with its CI for every pair, X ranked above Y.

    Over the settings both were measured in and in which the entries differ (those the
    score counts); better is higher, or lower where the metric is better when lower.
    """
    counted = counted_settings(ranking)
    out = []
    for i, a in enumerate(ranking.entries):
        for b in ranking.entries[i + 1:]:
            shared = [s for s in counted if s in a.strata and s in b.strata]
            sign = -1.0 if a.lower else 1.0
            p = (probability_of_improvement_ci([sign * a.strata[s] for s in shared],
                                               [sign * b.strata[s] for s in shared],
                                               reps=ranking.reps, confidence=confidence,
                                               seed=ranking.seed)
                 if shared else (math.nan, math.nan, math.nan))
            out.append({"x": a.detector, "y": b.detector, **_interval(p), "settings": len(shared)})
    return out


def to_document(ranking: Ranking, task: str, main: str, *, images: dict[str, str] | None = None,
                confidence: float = CONFIDENCE) -> dict[str, Any]:
    """The leaderboard of ``ranking`` as a JSON-ready dict (NaN as None).

    ``images`` maps a picture's role (``profile``, ``improvement``) to its path relative to
    the page that shows it.
    """
    labels = sorted({c.split("_", 1)[1] for e in ranking.entries for c in e.detection
                     if c.startswith("auroc_")})
    columns = list(dict.fromkeys(c for e in ranking.entries for c in e.extra))
    alone = one_run_per_setting(ranking)
    counted = counted_settings(ranking)
    document = {
        "format": FORMAT, "task": task, "metric": main,
        "lower_is_better": bool(ranking.entries and ranking.entries[0].lower),
        "setting_keys": ranking.keys, "settings": ranking.settings,
        "ranges": {s: {"worst": w, "best": b} for s, (w, b) in ranking.ranges.items()},
        "left_out": ranking.left_out, "replicate": ranking.replicate,
        "rescaled_per_run": ranking.replicate == REPLICATE,
        "confidence": confidence, "reps": ranking.reps, "seed": ranking.seed,
        "one_run_per_setting": alone, "labels": labels, "columns": columns,
        "entries": [_entry(i, e, counted) for i, e in enumerate(ranking.entries, 1)],
        "separations": None if alone else separations(ranking),
        "paired": paired(ranking, confidence),
        "improvement": improvements(ranking, confidence),
        "images": dict(images or {}),
    }
    return clean(document)


def clean(value: Any) -> Any:
    """``value`` with every NaN float replaced by None and numpy scalars made plain."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):  # numpy scalars
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def write_document(document: dict[str, Any], path: str | Path) -> Path:
    """Write ``document`` as indented JSON to ``path``, whole or not at all."""
    text = json.dumps(document, indent=1, allow_nan=False) + "\n"
    return atomic_write(path, lambda f: f.write(text.encode()))


def read_document(path: str | Path) -> dict[str, Any]:
    """A leaderboard document written by [write_document][ioda.report.leaderboard.document.write_document]."""
    document = json.loads(Path(path).read_text())
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        found = document.get("format") if isinstance(document, dict) else type(document).__name__
        raise IODAError(f"{path} is not a leaderboard document: format {found!r}, "
                         f"expected {FORMAT!r}")
    return document
