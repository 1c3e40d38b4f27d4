"""Runtime monitors: the window wrapper, the policy-aware action spread, watching without acting."""

import numpy as np
import pytest

import ioda
from ioda.bench.compose import compose
from ioda.bench.configs import plugin_params
from ioda.core.synthetic import far_states, trajectories


@pytest.fixture(scope="module")
def history():
    return trajectories(1200, 2, steps=60, seed=0)


def window(history, **params):
    return ioda.build(history, "window", "l1", "kdtree", detector_params={"inner": "knn", **params})


# -- the window wrapper ---------------------------------------------------------------------


@pytest.mark.parametrize("aggregate", ["max", "mean"])
def test_window_aggregates_the_last_w_inner_scores(history, aggregate):
    det = window(history, w=3, aggregate=aggregate).detector
    states = np.vstack([history.states[:4], far_states(history, 1, seed=1), history.states[4:7]])
    inner = det.inner_.score(states)
    det.reset()
    got = det.score_next(states)
    reduce = np.max if aggregate == "max" else np.mean
    want = [reduce(inner[max(0, t - 2):t + 1]) for t in range(len(states))]
    np.testing.assert_allclose(got, want)
    assert got[6] == pytest.approx(reduce(inner[4:7]))  # the far state still in the window


def test_cusum_is_the_largest_recent_standardised_sum(history):
    det = window(history, w=4, aggregate="cusum", drift=0.5).detector
    states = history.states[100:110]
    z = (det.inner_.score(states) - det.center_) / det.scale_ - 0.5
    det.reset()
    got = det.score_next(states)
    for t in range(len(states)):
        recent = z[max(0, t - 3):t + 1]
        sums = [recent[j:].sum() for j in range(len(recent))]
        assert got[t] == pytest.approx(max(0.0, max(sums)))


def test_the_controller_resets_the_window_at_each_episode(history):
    step = window(history, w=5)
    far = far_states(history, 1, seed=2)[0]
    ctrl = ioda.Controller(lambda s: np.zeros(2), ioda.Partition([0], 2), "ioda", ioda=step)
    ctrl.reset()
    ctrl.act(far, [0.0])
    _, still = ctrl.act(history.states[10], [0.0])
    assert still["ood"]  # the far state is in the window
    ctrl.reset()
    _, fresh = ctrl.act(history.states[10], [0.0])
    assert not fresh["ood"]
    assert fresh["score"] == pytest.approx(step.detector.score(history.states[10])[0])


def test_window_threshold_is_calibrated_on_the_aggregate_of_d_episodes(history):
    one = window(history, w=1).detector
    five = window(history, w=5).detector
    assert five.threshold_ > one.threshold_  # a max over 5 steps runs higher


def test_window_composes_in_config():
    cfg = compose("config", ["detector=window", "detector.inner=deep_svdd", "detector.w=5",
                             "detector.aggregate=cusum"])
    assert cfg.detector.name == "window"
    assert plugin_params(cfg.detector) == {"inner": "deep_svdd", "w": 5, "aggregate": "cusum",
                                           "inner_params": None, "drift": 0.5, "quantile": 0.99}


@pytest.mark.parametrize("params, match", [
    ({"aggregate": "median"}, "aggregate"), ({"w": 0}, "w"),
    ({"inner": "nope"}, "unknown detector 'nope'"),
])
def test_window_refuses_bad_parameters_by_name(history, params, match):
    with pytest.raises(ioda.IODAError, match=match):
        window(history, **params)


def test_window_conformal_calibration_runs_the_held_out_episodes_from_their_start(history):
    step = ioda.build(history, "window", "l1", "kdtree",
                      detector_params={"inner": "knn", "w": 4},
                      calibration={"method": "conformal", "alpha": 0.1, "holdout": 0.3})
    assert step.detector.calibration_["n_scores"] == 360  # 6 of 20 episodes, 60 steps each
    assert step.provenance["calibration"]["alpha"] == 0.1


# -- the policy-aware monitor -----------------------------------------------------------------


def cubic(states):
    return np.asarray(states) ** 3


def test_action_spread_needs_the_policy(history):
    with pytest.raises(ioda.IODAError, match="needs the policy"):
        ioda.build(history, "action_spread", "l1", "kdtree")


def test_action_spread_scores_where_the_policy_swings(history):
    step = ioda.build(history, "action_spread", "l1", "kdtree", policy=cubic)
    det = step.detector
    far = far_states(history, 5, seed=3)
    assert det.score(far).min() > det.threshold_  # a cubic policy swings far out
    flat = ioda.build(history, "action_spread", "l1", "kdtree", policy=lambda s: np.tanh(50 * s))
    assert flat.detector.score(far).max() < 1e-6  # a saturated policy agrees with itself
    assert det.score(history.states[:3]).tolist() == det.score(history.states[:3]).tolist()


def test_action_spread_counts_only_the_chosen_axes(history):
    def policy(s):
        s = np.asarray(s)
        return np.column_stack([s[:, 0] ** 3, np.zeros(len(s))])

    both = ioda.build(history, "action_spread", "l1", "kdtree", policy=policy).detector
    robot = ioda.build(history, "action_spread", "l1", "kdtree", policy=policy,
                       detector_params={"axes": [1]}).detector
    assert both.score(history.states[:5]).min() > 0
    assert np.all(robot.score(history.states[:5]) == 0)


def test_a_window_hands_the_policy_to_its_inner_monitor(history):
    step = ioda.build(history, "window", "l1", "kdtree", policy=cubic,
                      detector_params={"inner": "action_spread", "w": 3})
    assert step.detector.inner_.policy_ is cubic


# -- watching without acting ------------------------------------------------------------------


def test_a_monitor_watches_the_unaltered_policy(history):
    step = ioda.build(history, "knn", "l1", "kdtree")
    far = far_states(history, 1, seed=4)[0]
    ctrl = ioda.Controller(lambda s: np.asarray(s[:2]), ioda.Partition([0], 2), "rl", monitor=step)
    action, info = ctrl.act(far, [0.5])
    assert info["ood"] is True and info["score"] > step.detector.threshold_
    np.testing.assert_array_equal(action, [0.5, far[1]])  # the policy saw the real state
    assert info["policy_obs"] is not None and info["index"] == -1


def test_a_monitor_under_ioda_is_refused(history):
    step = ioda.build(history, "knn", "l1", "kdtree")
    with pytest.raises(ioda.IODAError, match="a monitor only watches"):
        ioda.Controller(np.asarray, ioda.Partition([0], 2), "ioda", ioda=step, monitor=step)


# -- the value gate -----------------------------------------------------------------------------


def test_value_gate_flags_where_the_inner_flags_and_the_critic_prefers_the_imagined(history):
    def critic(states, actions):  # values actions near 0 on axis 1, whatever the state
        return -np.abs(np.asarray(actions)[:, 1])

    policy = cubic  # large actions far out: the imagined state's small action is worth more
    gate = ioda.build(history, "value_gate", "l1", "kdtree", policy=policy,
                      detector_params={"critic": critic}).detector
    far = far_states(history, 20, seed=5)
    inner = gate.inner_.predict(far)
    gain = gate.gain(far)
    np.testing.assert_array_equal(gate.predict(far), inner & (gain > 0))
    assert (inner & (gain > 0)).any()
    spiteful = ioda.build(history, "value_gate", "l1", "kdtree", policy=policy,
                          detector_params={"critic": lambda s, a: -critic(s, a)}).detector
    assert not spiteful.predict(far).any()  # the critic prefers the real state's action
    assert gate.threshold_ == gate.inner_.threshold_


def test_value_gate_needs_a_critic(history):
    with pytest.raises(ioda.IODAError, match="value_gate needs critic"):
        ioda.build(history, "value_gate", "l1", "kdtree", policy=cubic)


@pytest.mark.slow
def test_the_shipped_sac_critic_is_sb3s_twin_minimum():
    import torch
    from stable_baselines3 import SAC

    from ioda.core.policy_files import load_sac_actor
    from ioda.core.sac_critic import load_sac_critic
    from ioda.tasks.nav2d import policy_path

    path = policy_path("leave_penalty", 0)
    model = SAC.load(path, device="cpu")  # the repository's own file: trusted
    obs = np.random.default_rng(0).normal(size=(6, 4)).astype(np.float32)
    actions = load_sac_actor(path)(obs)
    with torch.no_grad():
        q0, q1 = model.critic(torch.as_tensor(obs), torch.as_tensor(model.policy.scale_action(actions)))
    np.testing.assert_allclose(load_sac_critic(path)(obs, actions),
                               torch.minimum(q0, q1)[:, 0].numpy(), rtol=1e-5, atol=1e-5)
