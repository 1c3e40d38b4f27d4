"""Detection lead time: how many steps before a failure a monitor first flags.

A task marks each failing episode with its `failure_step`, the step at which the failure
began (nav2d: the first wrong command of an episode that did not succeed; pour: the first
step after which a bead was lost), -1 for an episode that did not fail; the monitor's
flags are the episode's `ood` array. A flag at the failure step itself counts (lead 0):
the step's flag acts on that step's own action.

Read it on episodes of the unaltered policy (condition `rl` with the step watching,
[Controller][ioda.Controller]'s `monitor`): under `ioda` the episode changes from the
first flag on, so a failure IODA prevented leaves the failing episodes uncounted.

[run_lead_time][ioda.core.lead_time.run_lead_time] gives a job's columns:
`lead_time_steps` (mean lead over the failing episodes flagged in time, NaN if none),
`lead_time_detected` (the share of failing episodes flagged in time, NaN if none failed)
and `lead_time_failures` (how many failed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ioda.core.errors import IODAError

COLUMNS = ("lead_time_steps", "lead_time_detected", "lead_time_failures")


def first_true(labels) -> int:
    """The index of the first True of a bool array, -1 if none.

    Example:
        >>> first_true([False, True, True]), first_true([False])
        (1, -1)
    """
    hits = np.flatnonzero(np.asarray(labels, dtype=bool).reshape(-1))
    return int(hits[0]) if len(hits) else -1


def failure_step(failed: bool, labels) -> int:
    """The first labelled step of a failed episode (-1 if it did not fail or none is labelled)."""
    return first_true(labels) if failed else -1


def lead_time(flags, failure: int) -> float:
    """Steps from the first flag to the failure step `failure`; NaN when nothing flagged in time.

    Example:
        >>> lead_time([False, True, False, False], 3), lead_time([False, False], 0)
        (2.0, nan)
    """
    if failure < 0:
        return math.nan
    f = np.asarray(flags, dtype=bool).reshape(-1)
    if failure >= len(f):
        raise IODAError(f"failure_step {failure} is beyond the episode's {len(f)} steps")
    first = first_true(f[:failure + 1])
    return math.nan if first < 0 else float(failure - first)


def run_lead_time(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """A job's lead-time columns from its rows' `failure_step` and `ood`; {} without `failure_step`."""
    if not rows or not all("failure_step" in row for row in rows):
        return {}
    leads = [lead_time(row["ood"], int(row["failure_step"])) for row in rows
             if int(row["failure_step"]) >= 0]
    detected = [x for x in leads if not math.isnan(x)]
    return {
        "lead_time_steps": float(np.mean(detected)) if detected else math.nan,
        "lead_time_detected": len(detected) / len(leads) if leads else math.nan,
        "lead_time_failures": float(len(leads)),
    }
