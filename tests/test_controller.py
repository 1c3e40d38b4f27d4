"""The controller: the three conditions, the info it reports, what it accepts, and the SB3 adapter."""

import time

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


# -- the three conditions ------------------------------------------------------------------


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


def test_stop_needs_the_stop_condition_to_hold():
    """Mutation: `condition == "stop" and failure(obs)` as `or`."""
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "rl", failure=lambda o: True)
    action, info = ctrl.act(np.array([1.0, 2.0]), [0.5])
    assert info["stopped"] is False
    np.testing.assert_array_equal(action, [0.5, 2.0])


def test_stop_zeroes_only_the_robot_axes():
    ctrl = ioda.Controller(lambda o: np.array([4.0, 3.0, -2.0]), ioda.Partition([1], 3), "stop",
                           failure=lambda o: True)
    action, info = ctrl.act(np.zeros(3), [0.7])
    assert info["stopped"] is True
    np.testing.assert_array_equal(action, [0.0, 0.7, 0.0])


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


@pytest.mark.parametrize(("condition", "extra", "message"), [
    ("ioda", {}, "condition 'ioda' needs an IODA step \\(ioda=...\\)"),
    ("stop", {}, r"condition 'stop' needs a failure predicate \(failure=obs -> bool\)"),
    ("pause", {}, "unknown condition 'pause'; available: rl, stop, ioda"),
])
def test_the_controller_names_what_a_condition_needs(condition, extra, message):
    with pytest.raises(ioda.IODAError, match=f"^{message}$"):
        ioda.Controller(policy, ioda.Partition([0], 2), condition, **extra)


def test_the_controller_keeps_its_parts(step):
    failure = _Counting()
    partition = ioda.Partition([0], 2)
    ctrl = ioda.Controller(policy, partition, "ioda", ioda=step, failure=failure)
    assert (ctrl.policy, ctrl.partition, ctrl.condition, ctrl.ioda, ctrl.failure) == (
        policy, partition, "ioda", step, failure)
    with pytest.raises(ioda.IODAError, match="needs an IODA step"):  # the default condition
        ioda.Controller(policy, partition)


# -- the info of a step --------------------------------------------------------------------


def test_the_rl_info_is_the_documented_defaults():
    """Mutations of each default: ood, score, policy_obs, distance, index, stopped, seconds."""
    obs = np.array([9.0, 7.0])
    action, info = ioda.Controller(policy, ioda.Partition([0], 2), "rl").act(obs, [0.5])
    assert info.keys() == {"ood", "score", "policy_obs", "distance", "index", "stopped", "ioda_seconds"}
    assert info["ood"] is False and info["score"] is None and info["policy_obs"] is obs
    assert info["distance"] == 0.0 and info["index"] == -1 and info["stopped"] is False
    assert info["ioda_seconds"] == 0.0
    np.testing.assert_array_equal(action, [0.5, 7.0])


def test_the_ioda_info_reports_the_step(step):
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "ioda", ioda=step)
    far = far_states(step.history, 1, seed=1)[0]
    before = time.perf_counter()
    action, info = ctrl.act(far, [0.25])
    elapsed = time.perf_counter() - before
    _, _, expected = step.imagine(far)
    assert info["ood"] is True and info["stopped"] is False
    assert info["score"] == pytest.approx(float(expected["score"][0]))
    assert info["distance"] == pytest.approx(float(expected["distance"][0])) and info["distance"] > 0
    assert info["index"] == int(expected["index"][0]) and isinstance(info["index"], int)
    assert 0 < info["ioda_seconds"] <= elapsed
    np.testing.assert_array_equal(info["policy_obs"], step.history.states[info["index"]])
    np.testing.assert_array_equal(action, [0.25, step.history.states[info["index"]][1]])


def test_a_familiar_state_keeps_its_score_and_defaults(step):
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "ioda", ioda=step)
    s = step.history.states[500] + 1e-4
    _, info = ctrl.act(s, [0.0])
    assert info["ood"] is False and info["distance"] == 0.0 and info["index"] == -1
    assert info["score"] == pytest.approx(float(step.imagine(s)[2]["score"][0]))
    assert info["policy_obs"] is not None and np.array_equal(info["policy_obs"], s)


# -- the observations and actions it takes -------------------------------------------------


def test_a_float32_observation_is_imagined_as_float32(step):
    """Mutation: `dtype.kind == "f"` as `!=`: a float32 observation would become float64."""
    seen = []
    ctrl = ioda.Controller(lambda o: seen.append(o) or np.zeros(2), ioda.Partition([0], 2), "ioda",
                           ioda=step)
    far = far_states(step.history, 1, seed=2)[0].astype(np.float32)
    _, info = ctrl.act(far, [0.0])
    assert info["ood"] and seen[0].dtype == np.float32


def test_an_integer_observation_is_not_rounded_when_imagined(step):
    seen = []
    ctrl = ioda.Controller(lambda obs: seen.append(obs) or np.zeros(2), ioda.Partition([0], 2), "ioda",
                           ioda=step)
    far = far_states(step.history, 1, seed=1)[0]
    _, info = ctrl.act(np.round(far).astype(np.int64), [0.0])
    assert info["ood"]
    np.testing.assert_array_equal(seen[0], step.history.states[info["index"]])
    assert seen[0].dtype == np.float64


def test_the_controller_refuses_a_batch_of_observations(step):
    ctrl = ioda.Controller(lambda obs: np.zeros(2), ioda.Partition([0], 2), "ioda", ioda=step)
    with pytest.raises(ioda.IODAError, match=r"one observation of shape \(d,\)"):
        ctrl.act(np.zeros((3, 2)), [0.0])


def test_the_controller_refuses_a_batch_naming_its_shape():
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "rl")
    with pytest.raises(ioda.IODAError, match=r"got shape \(2, 2\); step a batch one row at a time"):
        ctrl.act(np.zeros((2, 2)), [0.0])


def test_a_nan_policy_action_never_reaches_the_env():
    ctrl = ioda.Controller(lambda obs: np.array([np.nan, np.nan]), ioda.Partition([0], 2), "rl")
    with pytest.raises(ioda.IODAError, match="policy's output"):
        ctrl.act(np.zeros(2), [0.1])


@pytest.mark.parametrize("output", [np.array([True, False]), np.array(["0.5", "1"])])
def test_a_bool_or_string_policy_output_is_refused_not_coerced(output):
    """Mutation: `dtype=np.float64` dropped survives, because the cast is itself a coercion
    (True -> 1.0, "0.5" -> 0.5) of what compose would refuse, naming the policy."""
    ctrl = ioda.Controller(lambda obs: output, ioda.Partition([0], 2), "rl")
    with pytest.raises(ioda.IODAError, match=r"robot_action \(the policy's output\) must be numeric"):
        ctrl.act(np.zeros(2), [0.0])


# -- episode predicates --------------------------------------------------------------------


class _Counting(ioda.EpisodePredicate):
    def __init__(self):
        self.resets = 0

    def reset(self):
        self.resets += 1

    def __call__(self, obs):
        return False


def test_reset_resets_an_episode_predicate_only():
    predicate = _Counting()
    ctrl = ioda.Controller(policy, ioda.Partition([0], 2), "stop", failure=predicate)
    ctrl.reset()
    ctrl.reset()
    assert predicate.resets == 2
    ioda.Controller(policy, ioda.Partition([0], 2), "stop", failure=lambda o: False).reset()


def test_an_episode_predicate_must_say_when_the_task_fails():
    with pytest.raises(NotImplementedError):
        ioda.EpisodePredicate()(np.zeros(2))
    assert ioda.EpisodePredicate().reset() is None


# -- the SB3 adapter -----------------------------------------------------------------------


def test_sb3_model_through_the_adapter():
    env = gym.make("Pendulum-v1")
    model = SAC("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [8]})
    obs, _ = env.reset(seed=0)
    ctrl = ioda.Controller(ioda.sb3_policy(model), ioda.Partition([0], 1, robot_axes=[]), "rl")
    action, _ = ctrl.act(obs, [0.3])
    np.testing.assert_array_equal(action, [0.3])
    direct = ioda.sb3_policy(model)(obs)
    assert direct.shape == (1,) and np.all(np.abs(direct) <= 2.0)


def test_sb3_policy_acts_deterministically():
    """Mutation: `deterministic=True` as False (SAC then samples)."""
    env = gym.make("Pendulum-v1")
    model = SAC("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [8]})
    obs, _ = env.reset(seed=0)
    act = ioda.sb3_policy(model)
    first = act(obs)
    np.testing.assert_array_equal(first, model.predict(obs, deterministic=True)[0])
    assert all(np.array_equal(first, act(obs)) for _ in range(5))
