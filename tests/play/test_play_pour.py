"""A short scripted pour episode through the window: the wrist follows the keys; the job is a pour job."""

import json

import numpy as np
import pandas as pd

from ioda.core.results import job_problem
from ioda.play.app import play

STEP_DEG = np.degrees(1.5 * 0.05)  # the wrist's roll per step at a full command (4.3 deg)


def test_a_short_pour_episode_rolls_the_wrist_while_the_key_is_held(compose_play, key_log, tmp_path):
    log = [{"screen": "episode/*", "frame": 2, "down": "right"},
           {"screen": "episode/*", "frame": 14, "up": "right"}]
    cfg = compose_play("task=pour", "detector=knn", "task.history_rollouts=20", "task.max_steps=20",
                       "task.n_beads=30", "task.settle_s=0.1", "window.scene_every=4", "device=scripted",
                       f"device.log={key_log(log)}", "participant=p1", "condition=stop")
    summary = play(cfg, tmp_path / "job")
    assert job_problem(tmp_path / "job") is None and summary["trials"] == 1
    row = pd.read_csv(tmp_path / "job" / "results.csv").iloc[0]
    assert (row["task"], row["condition"], row["user"]) == ("pour", "stop", "human:p1")
    assert row["steps"] == 20 and np.isfinite(row["pour_error"])
    assert [c for c in row.index if c.startswith("bin_")] == [f"bin_{i}_g" for i in range(1, 6)]
    with np.load(tmp_path / "job" / "trajectories.npz") as arrays:
        roll = arrays["roll_deg_0"]  # the reset's roll first, then one per step
    assert abs(roll[2]) < 1.0  # nothing pressed for the first two steps
    assert abs((roll[14] - roll[2]) - 12 * STEP_DEG) < 5.0  # 12 steps at the full rate
    assert abs(roll[-1] - roll[15]) < 2.0  # released: the wrist holds its angle
    keys = json.loads((tmp_path / "job" / "keys_0.json").read_text())
    assert [(k["frame"], k.get("down") or k.get("up")) for k in keys] == [(2, "right"), (14, "right")]
    assert (tmp_path / "job" / "video_0.gif").stat().st_size > 0


def test_familiarization_replays_a_carry_of_d_from_its_start(compose_play):
    from ioda.play.session import Session

    cfg = compose_play("task=pour", "detector=knn", "task.n_beads=30", "window.scene_every=50",
                       "device=scripted")
    session = Session(cfg)
    try:
        seen = session.replay(1)  # a carry from the bed's start to another location
        history = session.setup.history
        carry = history.states[history.episode_ids == 1]
    finally:
        session.close()
    assert len(seen) == len(carry)
    # the same start, goal and actions: the cup follows D's carry (the beads barely weigh on it)
    np.testing.assert_allclose(seen.states[:, :3], carry[:, :3], atol=0.01)
