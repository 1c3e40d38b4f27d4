"""Detection measured directly: the detector's score against per-step oracle labels.

A task labels each step of an episode with what it knows and the detector does not
(nav2d: whether the robot is outside the workspace; whether the policy acts differently
there than at the nearest familiar state). It returns each label as a ``(T,)`` bool
array named ``oracle_<label>`` from [Task.results][ioda.Task.results], beside the
episode's ``detector_score`` and ``ood`` arrays (see [ioda.core.episode.Episode][]).
[run_detection][ioda.core.detection.run_detection] pools a run's steps and gives, per
label, the AUROC of the score, the true- and false-positive rates of the detector's
own flags (its threshold), and the share of positive steps; and the share of steps
flagged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.stats import rankdata

from ioda.core.errors import IODAError

ORACLE_PREFIX = "oracle_"


def auroc(scores, labels) -> float:
    """Area under the ROC curve of ``scores`` for the bool ``labels`` (ties count half).

    The Mann-Whitney statistic divided by ``positives * negatives``: the chance that a
    random positive step scores above a random negative one. NaN when either class is
    empty or a score is NaN (no detector scored the steps).

    Example:
        >>> auroc([0.1, 0.4, 0.35, 0.8], [False, False, True, True])
        0.75
    """
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    y = np.asarray(labels).reshape(-1)
    if y.dtype != bool:
        raise IODAError(f"labels must be a bool array, got dtype {y.dtype}")
    if s.shape != y.shape:
        raise IODAError(f"scores {s.shape} and labels {y.shape} must have the same shape")
    pos, neg = int(y.sum()), int((~y).sum())
    if pos == 0 or neg == 0 or np.isnan(s).any():
        return math.nan
    ranks = rankdata(s)  # average ranks: a tie between a positive and a negative counts 1/2
    u = ranks[y].sum() - pos * (pos + 1) / 2
    return float(u / (pos * neg))


def detection_metrics(scores, flagged, labels) -> dict[str, float]:
    """AUROC of ``scores``, and TPR and FPR of ``flagged``, against the bool ``labels``.

    Returns ``{"auroc", "tpr", "fpr", "positive"}``; ``positive`` is the share of
    positive steps. A rate with no step to count is NaN.
    """
    f = np.asarray(flagged, dtype=bool).reshape(-1)
    y = np.asarray(labels, dtype=bool).reshape(-1)
    if f.shape != y.shape:
        raise IODAError(f"flags {f.shape} and labels {y.shape} must have the same shape")
    pos, neg = int(y.sum()), int((~y).sum())
    return {
        "auroc": auroc(scores, y),
        "tpr": float(f[y].mean()) if pos else math.nan,
        "fpr": float(f[~y].mean()) if neg else math.nan,
        "positive": float(y.mean()) if len(y) else math.nan,
    }


def run_detection(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Run-level detection columns pooled over every step of every episode in ``rows``.

    Each row holds the episode's ``detector_score`` and ``ood`` arrays and its ``oracle_<label>``
    arrays, one entry per step. Returns ``flagged_fraction`` and, per label,
    ``auroc_<label>``, ``tpr_<label>``, ``fpr_<label>`` and ``positive_<label>``; an
    empty dict when the rows carry no oracle label.

    Raises:
        IODAError: when a label array does not have one entry per step.
    """
    labels = sorted({k for row in rows for k in row if k.startswith(ORACLE_PREFIX)})
    if not rows or not labels:
        return {}
    score = np.concatenate([np.asarray(r["detector_score"], dtype=np.float64) for r in rows])
    flags = np.concatenate([np.asarray(r["ood"], dtype=bool) for r in rows])
    out: dict[str, float] = {"flagged_fraction": float(flags.mean()) if len(flags) else math.nan}
    for key in labels:
        parts = [np.asarray(r[key], dtype=bool) for r in rows]
        if any(len(p) != len(r["ood"]) for p, r in zip(parts, rows, strict=True)):
            raise IODAError(f"{key} must hold one label per step of its episode")
        name = key[len(ORACLE_PREFIX):]
        for metric, value in detection_metrics(score, flags, np.concatenate(parts)).items():
            out[f"{metric}_{name}"] = value
    return out
