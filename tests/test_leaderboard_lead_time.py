"""The leaderboard's detection lead time, from jobs that watched the unaltered policy."""

import math

import pandas as pd

from ioda.report.leaderboard.lead import lead_times
from ioda.report.leaderboard.markdown import lead_time_table


def _jobs(rows):
    """Results rows (two episodes per job) from ``(job, detector, seed, steps, detected, failures)``."""
    out = []
    for job, detector, seed, steps, detected, failures in rows:
        for episode in range(2):
            out.append({"job": job, "task": "t", "condition": "rl", "detector": detector,
                        "policy_seed": seed, "episode": episode, "lead_time_steps": steps,
                        "lead_time_detected": detected, "lead_time_failures": failures})
    return pd.DataFrame(out)


def test_lead_time_averages_jobs_per_seed_then_takes_a_ci_across_seeds():
    frame = _jobs([(0, "a", 0, 10.0, 1.0, 2), (1, "a", 0, 20.0, 0.5, 2),
                   (2, "a", 1, 30.0, 1.0, 4), (3, "b", 0, math.nan, 0.0, 2),
                   (4, "b", 1, 4.0, 0.25, 4)])
    ioda_row = frame.iloc[:1].assign(condition="ioda", job=9, lead_time_failures=math.nan)
    entries = lead_times(pd.concat([frame, ioda_row]), "t")
    assert [e["detector"] for e in entries] == ["a", "b"]  # more failures flagged first
    a, b = entries
    assert (a["jobs"], a["failures"]) == (3, 8)
    assert a["detected"]["mean"] == (0.75 + 1.0) / 2  # seed 0's jobs averaged first
    assert a["steps"]["mean"] == (15.0 + 30.0) / 2
    assert b["steps"]["mean"] == 4.0 and math.isnan(b["steps"]["half"])  # one seed flagged in time


def test_no_watching_jobs_no_lead_time():
    frame = _jobs([(0, "a", 0, 1.0, 1.0, 1)]).assign(condition="ioda")
    assert lead_times(frame, "t") == []
    assert lead_times(frame.drop(columns=["lead_time_steps"]), "t") == []


def test_the_table_shows_each_detector_with_its_cis():
    table = lead_time_table({"lead_time": lead_times(_jobs([(0, "a", 0, 10.0, 1.0, 2),
                                                            (1, "a", 1, 20.0, 0.5, 2)]), "t")})
    assert table.splitlines()[2].startswith("| a | 2 | 4 | 0.75 ± ")
