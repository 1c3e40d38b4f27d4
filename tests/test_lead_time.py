"""Detection lead time: steps from a monitor's first flag to the failure, per episode and per job."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import ioda
from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.lead_time import failure_step, first_true, lead_time, run_lead_time


def test_lead_time_counts_back_from_the_failure_to_the_first_flag():
    assert lead_time([False, True, True, False, False], 4) == 3.0
    assert lead_time([False, False, True], 2) == 0.0  # flagged at the failing step: in time
    assert math.isnan(lead_time([False, False, False, True], 2))  # flagged after: too late
    assert math.isnan(lead_time([True, True], -1))  # no failure


def test_a_failure_step_beyond_the_episode_is_refused():
    with pytest.raises(ioda.IODAError, match="failure_step 5 is beyond the episode's 3 steps"):
        lead_time([False] * 3, 5)


def test_failure_step_is_the_first_label_of_a_failed_episode():
    labels = [False, False, True, True]
    assert failure_step(True, labels) == 2
    assert failure_step(False, labels) == -1
    assert first_true([]) == -1


def test_job_columns_average_over_failing_episodes_only():
    rows = [
        {"failure_step": 4, "ood": np.array([0, 1, 0, 0, 0], bool)},   # lead 3
        {"failure_step": 2, "ood": np.array([0, 0, 1, 1], bool)},      # lead 0
        {"failure_step": 1, "ood": np.array([0, 0, 1], bool)},         # missed
        {"failure_step": -1, "ood": np.array([1, 1, 1], bool)},        # no failure: not counted
    ]
    out = run_lead_time(rows)
    assert out == {"lead_time_steps": 1.5, "lead_time_detected": 2 / 3, "lead_time_failures": 3.0}


def test_no_failure_gives_nan_and_no_label_gives_no_columns():
    out = run_lead_time([{"failure_step": -1, "ood": np.zeros(3, bool)}])
    assert math.isnan(out["lead_time_steps"]) and math.isnan(out["lead_time_detected"])
    assert out["lead_time_failures"] == 0.0
    assert run_lead_time([{"ood": np.zeros(3, bool)}]) == {}


def test_pour_failure_is_the_first_step_a_bead_was_lost():
    from ioda.tasks.pour.task import _spill_step

    infos = [{"beads_lost": n} for n in (1, 1, 1, 3, 4)]  # the reset's first
    assert _spill_step(SimpleNamespace(infos=infos)) == 2  # step 2's action lost them
    assert _spill_step(SimpleNamespace(infos=[{"beads_lost": 0}] * 4)) == -1


@pytest.mark.slow
def test_nav2d_labels_failures_and_a_watching_monitor_gives_their_lead_time():
    run = Run(compose("config", ["task=nav2d", "task.level=far", "task.max_steps=80",
                                 "detector=knn", "condition=rl", "cache_dir=null"]))
    step = run.step()
    controller = ioda.Controller(run.setup.policy, run.setup.partition, "rl", monitor=step)
    env = run.env(controller)
    rows = []
    for episode in range(3):
        trial = run.trial(episode)
        rows.append(run.row(trial, run.episode(trial, env), episode=episode))
    for row in rows:
        wrong = np.asarray(row["oracle_wrong"])
        assert row["failure_step"] == (-1 if row["success"] else first_true(wrong))
    assert any(row["failure_step"] >= 0 for row in rows)
    assert any(row["ood"].any() for row in rows)  # the monitor's flags are recorded
    out = run_lead_time(rows)
    assert out["lead_time_failures"] == sum(row["failure_step"] >= 0 for row in rows)
