"""A third-party-style task: drive a point along a line to the origin; the user drives axis 0.

Small enough to run in milliseconds, and complete: its own env, user, policy, history,
config folder (``line_conf``), results with a main metric, declared columns and an oracle
label. The tests of `ioda.testing.check_task` break one rule of it at a time.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import numpy as np

import ioda


class LineEnv(gym.Env):
    """A point in ``[-5, 5]^2`` moved by ``0.1 * action`` per step; done near the origin."""

    observation_space = gym.spaces.Box(-5.0, 5.0, shape=(2,), dtype=np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.pos = self.np_random.uniform(-1.0, 1.0, size=2)
        return self.pos.copy(), {}

    def step(self, action):
        self.pos = np.clip(self.pos + 0.1 * np.asarray(action, float), -5.0, 5.0)
        done = bool(np.abs(self.pos).max() < 0.05)
        return self.pos.copy(), -float(np.abs(self.pos).sum()), done, False, {}


class ToOrigin(ioda.User):
    """Steer axis 0 toward 0 with a saturated P-controller."""

    def __init__(self, gain: float = 5.0):
        self.gain = gain

    def act(self, obs, info):
        return np.clip([-self.gain * obs[0]], -1.0, 1.0)


def policy(obs):
    """Both axes toward the origin."""
    return np.clip(-3.0 * np.asarray(obs), -1.0, 1.0)


class Line(ioda.Task):
    """The line task: the user drives x, the policy y, to the origin."""

    name: ClassVar[str] = "line"
    main_metric: ClassVar[str] = "final_distance"
    lower_is_better: ClassVar[bool] = True
    time_metric: ClassVar[str] = "steps"
    default_user: ClassVar[str] = "line_to_origin"
    conf_dir: ClassVar[Path] = Path(__file__).parent / "line_conf"
    columns: ClassVar[dict[str, str]] = {
        "final_distance": "L1 distance from the origin at the end",
        "oracle_outside": "per step: the point is outside [-1, 1]^2, where D never was",
    }

    def setup(self, cfg):
        rng = np.random.default_rng(0)
        states = np.concatenate([np.linspace(p, 0, 20) for p in rng.uniform(-1, 1, (30, 2))])
        history = ioda.History(states, np.repeat(np.arange(30), 20), np.roll(states, -1, axis=0))

        def effect(w, s, u):  # the user's x command moves x by 0.1 per unit
            w[0] = s[0] + 0.1 * u[0]
            return w

        return ioda.TaskSetup(env=LineEnv(), policy=policy, history=history,
                              partition=ioda.Partition([0], 2), max_steps=int(cfg.max_steps),
                              failure=lambda obs: bool(np.abs(obs).max() > 1.0),
                              expectation=ioda.UserExpectation(history, effect))

    def trial(self, setup, make_user, rng, *, seed, episode):
        return ioda.Trial(user=make_user(), reset_seed=int(rng.integers(2**31)))

    def results(self, setup, trial, episode):
        states = episode.observations[:-1]
        return {"final_distance": float(np.abs(episode.observations[-1]).sum()),
                "oracle_outside": np.abs(states).max(axis=1) > 1.0}
