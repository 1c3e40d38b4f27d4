"""PartitionedControl turns a real gymnasium env into a partitioned-control env."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ioda


def linear_policy(obs):
    return np.tanh(np.asarray(obs[:2]) * 0.5)


@pytest.fixture(scope="module")
def reacher_history():
    env = gym.make("Reacher-v5")
    states = []
    obs, _ = env.reset(seed=0)
    for _ in range(600):
        states.append(obs)
        obs, _, term, trunc, _ = env.step(linear_policy(obs).astype(np.float32))
        if term or trunc:
            obs, _ = env.reset()
    return ioda.History(np.array(states))


@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_wrapped_reacher_passes_check_env(reacher_history, condition):
    step = ioda.build(reacher_history, detector="knn", metric="l1", search="kdtree")
    ctrl = ioda.Controller(linear_policy, ioda.Partition([0], 2), condition, ioda=step,
                           failure=lambda obs: abs(obs[8]) > 0.1)
    env = ioda.PartitionedControl(gym.make("Reacher-v5").unwrapped, ctrl)
    check_env(env, skip_render_check=True)  # warns that env is wrapped: the wrapper is under test
    assert env.action_space.shape == (1,)


def test_step_reports_controller_info(reacher_history):
    step = ioda.build(reacher_history, detector="knn", metric="l1", search="kdtree")
    ctrl = ioda.Controller(linear_policy, ioda.Partition([1], 2), "ioda", ioda=step)
    env = ioda.PartitionedControl(gym.make("Reacher-v5"), ctrl)
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.array([0.1], dtype=np.float32))
    assert set(info["ioda"]) >= {"ood", "distance", "index", "policy_obs"}
    assert env.last_ioda_seconds > 0


def test_env_action_space_must_match_partition():
    ctrl = ioda.Controller(linear_policy, ioda.Partition([0], 3), "rl")
    with pytest.raises(ioda.IODAError, match=r"Box of shape \(3,\)"):
        ioda.PartitionedControl(gym.make("Reacher-v5"), ctrl)


def test_step_before_reset_is_an_error():
    ctrl = ioda.Controller(linear_policy, ioda.Partition([0], 2), "rl")
    env = ioda.PartitionedControl(gym.make("Reacher-v5"), ctrl)
    with pytest.raises(ioda.IODAError, match="reset"):
        env.step(np.zeros(1, dtype=np.float32))


# -- actions outside the env's bounds ------------------------------------------------------


def test_out_of_bounds_actions_are_clipped_and_counted_or_refused():
    import gymnasium as gym

    class Line(gym.Env):
        observation_space = gym.spaces.Box(-9.0, 9.0, shape=(2,))
        action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,))

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(2, dtype=np.float32), {}

        def step(self, action):
            return np.asarray(action, dtype=np.float32), 0.0, False, False, {}

    ctrl = ioda.Controller(lambda obs: np.array([0.0, 3.0]), ioda.Partition([0], 2), "rl")
    clipping = ioda.PartitionedControl(Line(), ctrl)
    clipping.reset(seed=0)
    obs, *_ = clipping.step([0.5])
    np.testing.assert_allclose(obs, [0.5, 1.0])
    assert clipping.clipped_steps == 1
    strict = ioda.PartitionedControl(Line(), ctrl, clip=False)
    strict.reset(seed=0)
    with pytest.raises(ioda.IODAError, match="outside the env's action bounds"):
        strict.step([0.5])


def test_the_wrapper_records_its_clip_choice_for_gymnasiums_spec(line_env):
    """Mutation: `RecordConstructorArgs.__init__` without `clip` (gymnasium rebuilds the
    wrapper from these kwargs, `env.spec`; the clip choice would be lost)."""
    env = line_env(clip=False)
    assert env._saved_kwargs["clip"] is False
