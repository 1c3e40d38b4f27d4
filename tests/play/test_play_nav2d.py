"""A scripted nav2d episode through the window: recorded as ioda-bench records a simulated one."""

import json

import numpy as np
import pandas as pd
import pytest

from ioda.core.history import History
from ioda.core.results import job_problem
from ioda.play.app import play
from ioda.play.devices import key_log_for
from ioda.play.screenshots import keys_only_user

FAST = ["task=nav2d", "detector=knn", "search=kdtree", "task.history_rollouts=40", "task.max_steps=160",
        "device=scripted", "participant=tester"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A nav2d episode played through the window from the key log of a simulated person with keys only."""
    from ioda.bench.compose import compose

    tmp = tmp_path_factory.mktemp("nav2d")
    cfg = compose("play", [f"cache_dir={tmp / 'cache'}", "window.realtime=false", *FAST])
    simulated = keys_only_user(cfg)
    log = key_log_for(simulated.user_actions[:, 0])
    (tmp / "script.json").write_text(json.dumps(log))
    cfg = compose("play", [f"cache_dir={tmp / 'cache'}", "window.realtime=false", *FAST,
                           f"device.log={tmp / 'script.json'}", f"append_history={tmp / 'mine.npz'}"])
    summary = play(cfg, tmp / "job")
    return simulated, log, summary, tmp


def test_the_windowed_episode_is_the_simulated_one_driven_by_the_same_keys(recorded):
    simulated, _, summary, tmp = recorded
    assert simulated.success, "the keys-only user should reach both subgoals and then the goal"
    with np.load(tmp / "job" / "trajectories.npz") as arrays:
        np.testing.assert_allclose(arrays["trajectory_0"], simulated.observations[:, :2])
        np.testing.assert_array_equal(arrays["ood_0"], simulated.ood)
    row = pd.read_csv(tmp / "job" / "results.csv").iloc[0]
    assert bool(row["success"]) and row["subgoals_reached"] == 2
    assert row["steps"] == simulated.steps and summary["trials"] == 1


def test_the_job_has_the_bench_format_with_the_person_as_user(recorded):
    _, _, _, tmp = recorded
    job = tmp / "job"
    assert job_problem(job) is None  # results.csv, trajectories.npz and summary.json whole
    row = pd.read_csv(job / "results.csv").iloc[0]
    assert row["user"] == "human:tester"
    assert (row["task"], row["condition"], row["detector"]) == ("nav2d", "ioda", "knn")
    for column in ("live_hz", "latency_ms", "latency_max_ms", "step_ms"):
        assert np.isfinite(row[column])
    config = json.loads((job / "summary.json").read_text())["config"]
    assert config["participant"] == "tester" and "window" not in config


def test_the_recorded_key_log_replays_the_script_and_a_video_is_written(recorded):
    _, log, _, tmp = recorded
    recorded_log = json.loads((tmp / "job" / "keys_0.json").read_text())
    assert [{**e, "screen": "episode/*"} for e in recorded_log] == log
    from PIL import Image

    with Image.open(tmp / "job" / "video_0.gif") as video:
        assert video.n_frames >= 2


def test_the_episode_was_appended_to_a_history(recorded):
    simulated, _, _, tmp = recorded
    history = History.load(tmp / "mine.npz")
    assert len(history) == simulated.steps and history.n_episodes == 1
    np.testing.assert_allclose(history.next_states[-1], simulated.observations[-1])


def test_restart_runs_the_trial_again_and_pause_holds_the_robot(compose_play, key_log, tmp_path):
    log = [{"screen": "episode/*", "frame": 0, "down": "right", "once": True},
           {"screen": "episode/*", "frame": 5, "down": "r", "once": True},  # restart: try 1 dropped
           {"screen": "episode/*", "frame": 3, "down": "space"},  # pause 4 frames (in both tries)
           {"screen": "episode/*", "frame": 7, "down": "space"}]
    cfg = compose_play(*FAST, "task.max_steps=12", f"device.log={key_log(log)}")
    play(cfg, tmp_path / "job")
    row = pd.read_csv(tmp_path / "job" / "results.csv").iloc[0]
    assert row["restarts"] == 1 and row["steps"] == 12
    keys = json.loads((tmp_path / "job" / "keys_0.json").read_text())
    assert [k.get("down") for k in keys if "down" in k] == ["space", "space"]  # the kept try only
    with np.load(tmp_path / "job" / "trajectories.npz") as arrays:
        person = arrays["trajectory_0"]
        user_x = np.diff(person[:, 0])
    # the kept try holds no key, so x (the person's axis) never moves; its 12 steps took
    # 16 frames, 4 of them paused
    assert len(person) == 13 and np.allclose(user_x, 0.0)
    assert keys[-1]["frame"] == 7


def test_quitting_keeps_the_finished_episodes(compose_play, key_log, tmp_path):
    quit_first = [{"screen": "episode/*", "frame": 3, "down": "escape"}]
    cfg = compose_play(*FAST, "task.max_steps=10", "episodes=3", f"device.log={key_log(quit_first)}")
    assert play(cfg, tmp_path / "none") is None and not (tmp_path / "none" / "results.csv").exists()
    # escape in the second episode (free play names its screens episode/<condition>/<i>)
    quit_second = [{"screen": "episode/ioda/1", "frame": 3, "down": "escape"}]
    cfg = compose_play(*FAST, "task.max_steps=10", "episodes=3", f"device.log={key_log(quit_second)}")
    summary = play(cfg, tmp_path / "one")
    assert summary["trials"] == 1 and job_problem(tmp_path / "one") is None
