"""What the per-level scripts (``nav2d_levels.py``, ``lander_levels.py``) share.

[arms][levels_table.arms] reads collected ``results.csv`` files into episode rows with an
``arm`` column (``rl``, ``stop``, ``ioda/<detector>``); [per_seed_table][levels_table.per_seed_table]
gives one row per setting and arm: each column's per-policy-seed means, their mean and
Student-t CI half width across seeds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import pandas as pd

from ioda.stats import mean_ci


def ioda_arm(frame: pd.DataFrame) -> pd.Series:
    """``ioda/<detector>``, the arm of an IODA row."""
    return "ioda/" + frame["detector"].astype(str)


def arms(paths: Sequence[Path], task: str,
         ioda_name: Callable[[pd.DataFrame], pd.Series] = ioda_arm) -> pd.DataFrame:
    """Episode rows of ``task`` from ``paths``, with an ``arm`` column; the first file wins.

    Rows with an ``error`` are left out; an arm found in an earlier file is not read again.
    """
    frames, seen = [], set()
    for path in paths:
        frame = pd.read_csv(path)
        frame = frame[frame["task"] == task].copy()
        if "error" in frame:
            frame = frame[frame["error"].isna()]
        frame["arm"] = frame["condition"].where(frame["condition"] != "ioda", ioda_name(frame))
        frame = frame[~frame["arm"].isin(seen)]
        seen |= set(frame["arm"])
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def per_seed_table(frame: pd.DataFrame, keys: Sequence[str], columns: Sequence[str],
                   means: Sequence[str] = ()) -> pd.DataFrame:
    """One row per ``keys`` + arm: ``seeds``, ``episodes``, each of ``columns`` with ``<c>_ci``.

    A column's value is the mean of its per-policy-seed means, ``<c>_ci`` the 95% t half
    width across seeds; each of ``means`` (where present) is the mean of the per-seed
    means alone.
    """
    rows = []
    for key, group in frame.groupby([*keys, "arm"], sort=True):
        row = dict(zip([*keys, "arm"], key, strict=True))
        row.update(seeds=group["policy_seed"].nunique(), episodes=len(group))
        by_seed = group.groupby("policy_seed")
        for column in columns:
            row[column], row[f"{column}_ci"] = mean_ci(by_seed[column].mean().astype(float))
        for column in means:
            if column in group:
                row[column] = by_seed[column].mean().mean()
        rows.append(row)
    return pd.DataFrame(rows)
