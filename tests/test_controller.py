"""The controller: the three conditions, and the SB3 adapter."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC

import ioda
from ioda.core.synthetic import far_states, trajectories


def policy(obs):
    """A policy whose action reveals the observation it was given."""
    return np.asarray(obs[:2], dtype=np.float64)


@pytest.fixture(scope="module")
def step():
    return ioda.build(trajectories(1000, 2, seed=0), detector="knn", metric="l1", search="kdtree")


def test_rl_feeds_the_real_state(step):
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "rl")
    action, info = ctrl.act(np.array([9.0, 7.0]), [0.5])
    np.testing.assert_array_equal(action, [0.5, 7.0])
    assert info["ood"] is False


def test_ioda_feeds_the_imagined_state_when_ood(step):
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "ioda", ioda=step)
    far = far_states(step.history, 1, seed=1)[0]
    action, info = ctrl.act(far, [0.5])
    nearest = step.history.states[info["index"]]
    assert info["ood"] is True
    np.testing.assert_allclose(action, [0.5, nearest[1]])
    assert info["ioda_seconds"] > 0


def test_ioda_leaves_familiar_states_alone(step):
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "ioda", ioda=step)
    s = step.history.states[500]
    action, info = ctrl.act(s, [0.0])
    assert info["ood"] is False
    np.testing.assert_allclose(action, [0.0, s[1]])


def test_stop_holds_robot_axes_while_failing():
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "stop", failure=lambda o: o[0] > 1)
    held, info = ctrl.act(np.array([2.0, 3.0]), [0.5])
    np.testing.assert_array_equal(held, [0.5, 0.0])
    assert info["stopped"]
    free, info = ctrl.act(np.array([0.0, 3.0]), [0.5])
    np.testing.assert_array_equal(free, [0.5, 3.0])
    assert not info["stopped"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"condition": "pause"}, "unknown condition 'pause'; available: rl, stop, ioda"),
        ({"condition": "ioda"}, "needs an IODA step"),
        ({"condition": "stop"}, "needs a failure predicate"),
    ],
)
def test_bad_conditions_are_refused(kwargs, message):
    with pytest.raises(ioda.IODAError, match=message):
        ioda.Controller(policy, ioda.Partition([0], 2), **kwargs)


def test_sb3_model_through_the_adapter():
    env = gym.make("Pendulum-v1")
    model = SAC("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [8]})
    obs, _ = env.reset(seed=0)
    ctrl = ioda.Controller(ioda.sb3_policy(model), ioda.Partition([0], 1, robot_axes=[]), "rl")
    action, _ = ctrl.act(obs, [0.3])
    np.testing.assert_array_equal(action, [0.3])
    direct = ioda.sb3_policy(model)(obs)
    assert direct.shape == (1,) and np.all(np.abs(direct) <= 2.0)
