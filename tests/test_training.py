"""The training pieces the tasks share: the rollout loop, its evaluation, the best checkpoint."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from ioda.core.errors import IODAError
from ioda.core.training import BestCheckpoint, evaluate, rollout


class Line(gym.Env):
    """x on a line; the action moves it (clipped by nothing here); reward -|x|; ends at x >= 3."""

    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    observation_space = gym.spaces.Box(-100.0, 100.0, shape=(1,), dtype=np.float32)

    def __init__(self, max_steps: int = 10):
        self.max_steps = max_steps
        self.sent: list[np.ndarray] = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(seed or 0) % 2, 0  # even seeds start at 0, odd ones at 1
        return np.array([self.x], dtype=np.float32), {"x": self.x}

    def step(self, action):
        self.sent.append(action)
        self.x += float(np.asarray(action).ravel()[0])
        self.t += 1
        info = {"x": self.x, "is_success": self.x >= 3}
        return (np.array([self.x], dtype=np.float32), -abs(self.x), self.x >= 3,
                self.t >= self.max_steps, info)


def test_rollout_records_every_step_and_sums_the_return_in_order():
    record = rollout(lambda obs: np.array([0.5]), Line(), seed=0)
    assert record.steps == 6 and record.terminated  # 0.5 a step from 0 to 3
    assert len(record.observations) == len(record.infos) == 7
    np.testing.assert_allclose(np.ravel(record.observations), np.arange(7) * 0.5)
    assert record.ret == -sum(0.5 * k for k in range(1, 7))
    assert record.final_info["is_success"] and record.infos[0] == {"x": 0.0}


def test_rollout_truncates_and_clips_to_the_action_space_only_when_asked():
    env = Line(max_steps=4)
    record = rollout(lambda obs: np.array([-7.0]), env, seed=0, clip=True)
    assert record.steps == 4 and not record.terminated
    assert all(a.dtype == np.float32 and a[0] == -1.0 for a in record.actions)
    assert env.sent == record.actions  # what was recorded is what was sent
    raw = rollout(lambda obs: np.array([-7.0]), env, seed=0)
    assert raw.actions[0][0] == -7.0 and raw.final_info["x"] == -28.0


def test_evaluate_resets_consecutive_seeds_and_measures_success_and_return():
    # From 0 (even seeds) 0.5 a step needs 6 steps; from 1 (odd seeds) 4; a budget of 5 steps.
    runs = evaluate(lambda obs: np.array([0.5]), Line(max_steps=5), episodes=4, seed=1,
                    succeeded=lambda r: r.final_info["is_success"])
    assert [r.steps for r in runs.rollouts] == [4, 5, 4, 5]
    assert runs.success == 0.5
    assert runs.mean_return == pytest.approx(np.mean([r.ret for r in runs.rollouts]))
    with pytest.raises(IODAError, match="episodes must be an integer >= 1, got 0"):
        evaluate(lambda obs: np.array([0.5]), Line(), episodes=0, seed=0, succeeded=bool)


class FakeModel:
    """What BestCheckpoint uses of an SB3 model: ``predict`` and ``save`` (to a buffer)."""

    def __init__(self):
        self.version = 0

    def predict(self, obs, deterministic=True):
        return np.array([float(self.version)]), None

    def save(self, buffer):
        buffer.write(f"model {self.version}".encode())


class FakeVecEnv:
    num_envs = 1


def test_best_checkpoint_evaluates_on_schedule_and_keeps_only_a_better_model(tmp_path):
    scores = {4: (0.5, -3.0), 8: (0.5, -5.0), 10: (0.5, -1.0)}  # 8 is worse, 10 (the end) better
    seen, scheduled = [], []

    def judge(policy):
        step = int(policy(np.zeros(1))[0])  # the policy is the model's, deterministic
        seen.append(step)
        return {"success": scores[step][0], "mean_return": scores[step][1]}

    out = tmp_path / "best.zip"
    checkpoint = BestCheckpoint(out, total=10, eval_every=4, evaluate=judge,
                                score=lambda r: (r["success"], r["mean_return"]),
                                schedule=lambda steps, env: scheduled.append(steps), progress=False)
    model = FakeModel()
    checkpoint.start(0, FakeVecEnv())
    for steps in range(1, 9):
        model.version = steps
        checkpoint.step(model, steps, FakeVecEnv())
    assert out.read_bytes() == b"model 4"  # step 8 did not beat step 4
    for steps in (9, 10):
        model.version = steps
        checkpoint.step(model, steps, FakeVecEnv())
    checkpoint.end()
    assert seen == [4, 8, 10] and scheduled == list(range(11))
    assert out.read_bytes() == b"model 10"
    assert [h.get("saved", False) for h in checkpoint.history] == [True, False, True]
    assert checkpoint.best == (0.5, -1.0) and checkpoint.best_step == 10
    assert checkpoint.best_result == {"success": 0.5, "mean_return": -1.0, "step": 10, "saved": True}
    assert [p.name for p in tmp_path.iterdir()] == ["best.zip"]  # no temporary file left


def test_best_checkpoint_refuses_a_bad_schedule(tmp_path):
    with pytest.raises(IODAError, match="eval_every must be an integer >= 1, got 0"):
        BestCheckpoint(tmp_path / "m.zip", 10, 0, evaluate=dict, score=tuple)
    with pytest.raises(IODAError, match="total must be an integer >= 1, got 2.5"):
        BestCheckpoint(tmp_path / "m.zip", 2.5, 1, evaluate=dict, score=tuple)
