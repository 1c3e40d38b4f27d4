"""The partition makes sense: the user's shoulder and the policy's elbow reach the target together."""

import ioda
import numpy as np
import pytest
from ioda.bench.app import run
from ioda.bench.compose import compose
from ioda.bench.configs import user_factory
from ioda.core.results import collect

from ioda_reacher import arm
from ioda_reacher.task import Reacher


def final_distances(cfg, policy=None, episodes=8):
    task = Reacher()
    setup = task.setup(cfg.task)
    controller = ioda.Controller(policy or setup.policy, setup.partition, "rl")
    env = ioda.PartitionedControl(setup.env, controller)
    out = []
    for episode in range(episodes):
        trial = task.trial(setup, user_factory(cfg), np.random.default_rng([0, episode]),
                           seed=0, episode=episode)
        record = ioda.run_episode(env, trial.user, setup.max_steps, seed=trial.reset_seed)
        out.append(task.results(setup, trial, record)["final_distance"])
    return np.array(out)


def test_the_user_and_the_policy_reach_together_a_still_elbow_does_not(cfg_of):
    cfg = cfg_of()
    together = final_distances(cfg)
    still_elbow = final_distances(cfg, policy=lambda obs: np.zeros(arm.ACTION_DIM))
    assert np.median(together) < 0.03 < 0.05 < np.median(still_elbow)


def test_the_results_agree_with_the_recorded_distances(cfg_of, tmp_path):
    run(cfg_of("condition=rl", "task.success_radius=0.5"), tmp_path / "out")
    with np.load(tmp_path / "out" / "trajectories.npz") as arrays:
        distance, tip, target = arrays["distance_0"], arrays["fingertip_0"], arrays["target_0"]
    frame = collect(tmp_path / "out")
    assert distance.shape == (51,) and tip.shape == (51, 2)
    np.testing.assert_allclose(np.linalg.norm(tip - target, axis=1), distance, atol=1e-5)
    assert frame["final_distance"][0] == pytest.approx(distance[-1], abs=1e-6)
    assert frame["success"].all()  # everything is within 0.5 m


def test_the_report_figure_is_drawn_from_the_job_folders(cfg_of, tmp_path):
    for condition in ("rl", "ioda"):
        run(cfg_of(f"condition={condition}"), tmp_path / "sweep" / condition)
    frame = collect(tmp_path / "sweep")
    drawn = Reacher().report_figures(frame, tmp_path / "sweep", tmp_path / "report")
    assert drawn == [tmp_path / "report" / "reacher_distances.png"] and drawn[0].stat().st_size
    assert Reacher().report_figures(frame[frame["task"] != "reacher"], tmp_path, tmp_path) == []


def test_the_experiment_preset_composes_as_a_sweep_of_the_conditions():
    cfg = compose("config", ["+experiment=compare_reacher"], return_hydra_config=True)
    assert cfg.task.name == "reacher" and cfg.user.name == "reacher_shoulder"
    assert cfg.user.lag_steps == 2 and str(cfg.hydra.mode) == "RunMode.MULTIRUN"
    assert cfg.hydra.sweeper.params.condition == "rl,stop,ioda"
