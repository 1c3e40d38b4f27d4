"""Issue 24: under ``rl`` and ``stop`` a NaN observation from the env was never checked (a
NaN-tolerant policy recorded NaN trajectories), and an observation that changed shape
mid-episode gave a numpy traceback. Both failed on the code before."""

import gymnasium as gym
import numpy as np
import pytest

import ioda


class Breaks(gym.Env):
    """A point on a line whose observation turns NaN (or grows an axis) after step ``at``."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), dtype=np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float64)

    def __init__(self, at: int, how: str):
        self.at, self.how = at, how

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.s = 0, np.zeros(2)
        return (np.full(2, np.nan) if self.at == 0 else self.s.copy()), {}

    def step(self, action):
        self.t += 1
        self.s = self.s + 0.1 * np.asarray(action)
        obs = self.s.copy()
        if self.t >= self.at:
            obs = np.array([np.nan, obs[1]]) if self.how == "nan" else np.append(obs, 0.0)
        return obs, 0.0, False, False, {}


class Still(ioda.User):
    def act(self, obs, info):
        return np.array([0.5])


def _env(condition, at, how):
    tolerant = lambda obs: np.array([0.0, 0.25])  # noqa: E731 - ignores its input, NaN included
    controller = ioda.Controller(tolerant, ioda.Partition([0], 2), condition,
                                 failure=(lambda obs: False) if condition == "stop" else None)
    return ioda.PartitionedControl(Breaks(at, how), controller)


@pytest.mark.parametrize("condition", ["rl", "stop"])
def test_a_nan_observation_is_refused_under_every_condition(condition):
    with pytest.raises(ioda.IODAError, match=r"observation after step 3 is not finite: entry \(0,\) "
                                             r"is nan \(NaN and inf are refused under every"):
        ioda.run_episode(_env(condition, 3, "nan"), Still(), 10, seed=0)


def test_a_nan_observation_at_reset_is_refused():
    with pytest.raises(ioda.IODAError, match="observation at reset is not finite"):
        ioda.run_episode(_env("rl", 0, "nan"), Still(), 10, seed=0)


def test_an_observation_that_changes_shape_is_refused_naming_both_shapes():
    with pytest.raises(ioda.IODAError, match=r"observation after step 2 has shape \(3,\), the "
                                             r"reset's had \(2,\)"):
        ioda.run_episode(_env("rl", 2, "grow"), Still(), 10, seed=0)


def test_finite_episodes_are_recorded_as_before(line_env):
    episode = ioda.run_episode(line_env(), Still(), 5, seed=0)
    assert episode.steps == 5 and np.isfinite(episode.observations).all()
