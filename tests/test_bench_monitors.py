"""The runtime monitors through ioda-bench: watching the unaltered policy, the task's critic, calibration."""

import json

import numpy as np
import pandas as pd
import pytest

from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.errors import IODAError

FAST = ["task=nav2d", "task.level=far", "episodes=3", "task.max_steps=80", "progress=false"]


@pytest.fixture
def cfg_of(tmp_path):
    def make(*overrides):
        return compose("config", [f"cache_dir={tmp_path / 'cache'}", *FAST, *overrides])

    return make


def _job(cfg, out):
    summary = Run(cfg).execute(out)
    return summary, pd.read_csv(out / "results.csv"), np.load(out / "trajectories.npz")


def test_a_watching_detector_leaves_the_episodes_of_rl_unchanged_and_reports_lead_time(cfg_of, tmp_path):
    _, plain, plain_traj = _job(cfg_of("condition=rl", "detector=knn"), tmp_path / "rl")
    _, watched, watched_traj = _job(cfg_of("condition=rl", "monitor=true", "detector=knn"),
                                    tmp_path / "watched")
    for key in plain_traj.files:  # the same states and actions: the monitor never acts
        if not key.startswith(("ood", "detector_score")):
            np.testing.assert_array_equal(plain_traj[key], watched_traj[key], err_msg=key)
    assert "lead_time_failures" not in plain
    assert watched["lead_time_failures"].notna().all()
    failed = (watched["failure_step"] >= 0).sum()
    assert watched["lead_time_failures"].iloc[0] == failed
    assert watched["ood_fraction"].sum() > plain["ood_fraction"].sum() == 0


def test_lead_time_is_left_out_of_jobs_that_act(cfg_of, tmp_path):
    _, rows, _ = _job(cfg_of("condition=ioda", "monitor=true", "detector=knn"), tmp_path / "ioda")
    assert "lead_time_failures" not in rows


def test_value_gate_reads_the_critic_of_the_tasks_policy(cfg_of, tmp_path):
    run = Run(cfg_of("detector=value_gate"))
    step = run.step()
    critic = step.detector.critic_
    obs = run.setup.history.states[:4]
    values = critic(obs, run.setup.policy(obs))
    assert values.shape == (4,) and np.isfinite(values).all()


def test_a_detector_that_needs_a_critic_names_the_missing_one(cfg_of):
    run = Run(cfg_of("detector=value_gate"))
    run.setup.load_critic = None  # a task that ships no critic for its policy
    with pytest.raises(IODAError, match=r"'value_gate' needs the policy's critic.*detector.critic=PATH"):
        run.step()


def test_conformal_calibration_is_a_config_choice_recorded_per_job(cfg_of, tmp_path):
    quantile, _, _ = _job(cfg_of("detector=knn"), tmp_path / "q")
    conformal, _, _ = _job(cfg_of("detector=knn", "calibration=conformal", "calibration.alpha=0.2"),
                           tmp_path / "c")
    assert quantile["calibration"] == "quantile" and conformal["calibration"] == "conformal"
    config = json.loads((tmp_path / "c" / "summary.json").read_text())["config"]
    assert config["calibration"] == {"name": "conformal", "alpha": 0.2, "holdout": 0.2,
                                     "unit": "step", "bin_steps": None, "seed": 0}
    # alpha = 0.2 (a 0.8 quantile of held-out scores) sits below D's own 0.99 quantile
    low = Run(cfg_of("detector=knn", "calibration=conformal", "calibration.alpha=0.2")).step()
    high = Run(cfg_of("detector=knn")).step()
    assert low.detector.threshold_ < high.detector.threshold_


def test_a_bad_calibration_value_is_refused_by_name(cfg_of):
    with pytest.raises(IODAError, match="calibration unit 'steps' is unknown; accepted: step, episode"):
        Run(cfg_of("detector=knn", "calibration=conformal", "calibration.unit=steps")).step()


def test_a_watching_job_in_a_vector_env_equals_the_serial_one(cfg_of, tmp_path):
    serial, rows, _ = _job(cfg_of("condition=rl", "monitor=true", "detector=knn"), tmp_path / "serial")
    vector, vrows, _ = _job(cfg_of("condition=rl", "monitor=true", "detector=knn", "vector_envs=2"),
                            tmp_path / "vector")
    timing = [c for c in rows if c.endswith("_ms_per_step")]
    pd.testing.assert_frame_equal(rows.drop(columns=timing), vrows.drop(columns=timing))
    assert vrows["lead_time_failures"].notna().all()
