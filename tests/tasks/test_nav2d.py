"""The Nav2D task: env, simulated user, episodes, expectation, shipped artefacts, training."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ioda
from ioda.core.policy_files import load_sac_actor
from ioda.tasks.nav2d import ENV_ID, POLICY_SEEDS, VARIANTS, history_path, policy_path
from ioda.tasks.nav2d.env import Nav2DEnv
from ioda.tasks.nav2d.history import ROLLOUTS
from ioda.tasks.nav2d.task import PARTITION, Nav2D, Nav2DSetup, layout_extras, user_effect
from ioda.tasks.nav2d.users import XPositionUser, sample_subgoals


def zero_policy(obs):
    return np.zeros((*np.shape(obs)[:-1], 2))


@pytest.fixture(scope="module")
def shipped():
    """The shipped leave_penalty policy and a slice of its history."""
    policy = load_sac_actor(policy_path("leave_penalty"))
    history = ioda.History.load(history_path("leave_penalty"))
    keep = history.episode_ids < 100
    small = ioda.History(history.states[keep], history.episode_ids[keep],
                         history.next_states[keep], history.actions[keep])
    return policy, small


# -- env ------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", VARIANTS)
def test_check_env(variant):
    env = gym.make(ENV_ID, variant=variant, render_mode="rgb_array")
    assert isinstance(env.unwrapped, Nav2DEnv) and env.unwrapped.variant == variant
    check_env(env.unwrapped)


def test_reset_places_robot_anywhere_and_rejects_bad_options():
    env = Nav2DEnv("return")
    obs, info = env.reset(seed=0, options={"start": (1.5, -0.5), "goal": (0.0, 1.0)})
    np.testing.assert_allclose(obs, [1.5, -0.5, 0.0, 1.0], atol=1e-6)
    assert not env.in_workspace(obs) and not info["in_workspace"]
    assert env.in_workspace([0.0, 0.0])
    with pytest.raises(ValueError, match="start"):
        env.reset(options={"start": (9.0, 0.0)})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"begin": (0.0, 0.0)})
    with pytest.raises(ValueError, match="variant"):
        Nav2DEnv("nope")


def test_random_starts_and_goals_lie_in_workspace():
    env = Nav2DEnv("leave_penalty")
    for seed in range(50):
        obs, _ = env.reset(seed=seed)
        assert env.in_workspace(obs[:2]) and env.in_workspace(obs[2:])


def test_return_variant_pays_for_y_motion_outside_only():
    rewards = {}
    for variant in VARIANTS:
        env = Nav2DEnv(variant)
        for name, start in (("out", (1.5, 0.0)), ("in", (0.0, 0.0))):
            env.reset(options={"start": start, "goal": (0.0, 2.0)})
            rewards[variant, name] = env.step(np.array([0.0, 1.0], dtype=np.float32))[1]
    assert rewards["return", "out"] < rewards["leave_penalty", "out"]
    assert rewards["leave_penalty", "out"] < rewards["leave_penalty", "in"]
    assert rewards["return", "in"] == pytest.approx(rewards["leave_penalty", "in"])


def test_episode_terminates_at_goal():
    env = Nav2DEnv("leave_penalty")
    env.reset(options={"start": (0.0, 0.0), "goal": (0.0, 0.12)})
    _, reward, terminated, truncated, _ = env.step(np.array([0.0, 1.0], dtype=np.float32))
    assert terminated and not truncated and reward > env.goal_bonus


def test_render_shades_workspace_grey():
    env = Nav2DEnv("leave_penalty", render_mode="rgb_array")
    env.reset(seed=0, options={"start": (0.0, -2.0), "goal": (0.0, 2.0)})
    img = env.render()
    assert img.shape == (240, 240, 3) and img.dtype == np.uint8
    assert (img[120, 120] == 200).all() and (img[120, 5] == 255).all()


# -- user -----------------------------------------------------------------------------


def test_sample_subgoals_outside_workspace_alternating_sides():
    env = Nav2DEnv("leave_penalty")
    for seed in range(30):
        layout = sample_subgoals(np.random.default_rng(seed), env, n=2)
        assert env.in_workspace(layout.start) and env.in_workspace(layout.goal)
        assert not any(env.in_workspace(g) for g in layout.subgoals)
        assert np.sign(layout.subgoals[0, 0]) == -np.sign(layout.subgoals[1, 0])
        ys = [layout.start[1], *layout.subgoals[:, 1], layout.goal[1]]
        assert np.all(np.diff(ys) > 0) or np.all(np.diff(ys) < 0)  # along the path
    with pytest.raises(ValueError, match="do not fit"):
        sample_subgoals(np.random.default_rng(0), env, n=5)


def episode_of(env, controller, user, max_steps, start, seed=None, expectation=None, history=None):
    """One nav2d episode through the task plugin's trial and results, from ``start``."""
    from scipy.spatial import cKDTree

    history = history or ioda.History(np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.05, 0.0, 1.0]]))
    setup = Nav2DSetup(env=env, policy=controller.policy, history=history, partition=PARTITION,
                       max_steps=max_steps, expectation=expectation,
                       nearest=cKDTree(history.states))
    layout = sample_subgoals(np.random.default_rng(0), env, n=len(user.subgoals))
    layout = type(layout)(start=np.asarray(start, float), goal=user.goal, subgoals=user.subgoals)
    task = Nav2D()
    trial = task.trial(setup, lambda **kw: user, np.random.default_rng(0), seed=0, episode=0)
    trial.extras.update(layout_extras(layout, user.radius, env))
    trial.reset_options = {"goal": user.goal, "start": layout.start}
    record = ioda.run_episode(ioda.PartitionedControl(env, controller), user, max_steps,
                              seed=seed, options=trial.reset_options, expectation=expectation,
                              succeeded=trial.succeeded)
    return {**record.summary(), **task.results(setup, trial, record)}


def test_user_reaches_subgoal_then_goal_in_open_plane():
    env = Nav2DEnv("leave_penalty", max_steps=200)
    user = XPositionUser([(1.2, 0.0)], goal=(-0.2, 0.0), gain=20.0)
    controller = ioda.Controller(zero_policy, ioda.Partition([0], 2), "rl")
    out = episode_of(env, controller, user, 200, start=(0.0, 0.0))
    assert out["subgoals_reached"] == 1 and out["success"]
    assert out["trajectory"][:, 0].max() >= 1.05  # it went out to the subgoal
    assert out["steps_to_success"] == pytest.approx(out["steps"])
    np.testing.assert_allclose(out["trajectory"][:, 1], 0.0)  # y never moved


def test_user_targets_and_lag():
    user = XPositionUser([(1.0, 0.0)], goal=(0.0, 1.0), gain=20.0, lag_steps=2)
    obs = lambda x: np.array([x, 0.5, 0.0, 1.0])  # noqa: E731
    assert user.act(obs(0.0))[0] == 1.0
    user.act(obs(0.98))
    assert user.act(obs(0.99))[0] == 1.0  # still acting on x = 0.0, two steps ago
    assert user.act(obs(0.99))[0] == pytest.approx(20.0 * (1.0 - 0.98))
    assert user.subgoals_reached == 0
    user.update(np.array([1.0, 0.1, 0.0, 1.0]))
    assert user.subgoals_reached == 1 and user.done
    np.testing.assert_allclose(user.current_target, [0.0, 1.0])
    with pytest.raises(ValueError, match="lag_steps"):
        XPositionUser([], goal=(0, 0), lag_steps=-1)


def test_user_noise_perturbs_command():
    quiet = XPositionUser([(0.0, 5.0)], goal=(0, 0), gain=1.0)
    noisy = XPositionUser([(0.0, 5.0)], goal=(0, 0), gain=1.0, noise=0.3,
                          rng=np.random.default_rng(0))
    obs = np.zeros(4)
    assert quiet.act(obs)[0] == 0.0
    assert np.std([noisy.act(obs)[0] for _ in range(200)]) == pytest.approx(0.3, rel=0.2)


# -- shipped artefacts, episodes, expectation ----------------------------------------


@pytest.mark.parametrize("seed", POLICY_SEEDS)
@pytest.mark.parametrize("variant", VARIANTS)
def test_shipped_history_matches_env(variant, seed):
    history = ioda.History.load(history_path(variant, seed))
    env = Nav2DEnv(variant)
    assert history.dim == env.observation_space.shape[0]
    assert history.n_episodes == ROLLOUTS
    assert history.next_states is not None and history.actions.shape == (len(history), 2)
    inside = np.mean([env.in_workspace(s) for s in history.states])
    assert inside > 0.99  # the user watched the task done inside the workspace
    last = np.r_[np.flatnonzero(np.diff(history.episode_ids)), len(history) - 1]
    reached = np.linalg.norm(history.next_states[last, :2] - history.next_states[last, 2:], axis=1)
    assert np.all(reached <= env.goal_radius)  # every watched rollout reached its goal


def test_expectation_matches_history_on_its_own_states(shipped):
    _, history = shipped
    env = Nav2DEnv("leave_penalty")
    expectation = ioda.UserExpectation(history, user_effect(env))
    for i in (0, 10, len(history) - 1):
        s, a, s_next = history.states[i], history.actions[i], history.next_states[i]
        assert expectation.deviation(s, a[:1], s_next) == pytest.approx(0.0, abs=1e-5)
    # a different user command moves the expected x by exactly its effect
    s = history.states[0]
    w = expectation.expected_next_state(s, [1.0])
    assert w[0] == pytest.approx(s[0] + env.max_speed)


@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_run_episode_under_each_condition(shipped, condition):
    policy, history = shipped
    env = Nav2DEnv("leave_penalty", max_steps=400)
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree")
    controller = ioda.Controller(policy, ioda.Partition([0], 2), condition,
                                 ioda=step, failure=lambda obs: not env.in_workspace(obs))
    layout = sample_subgoals(np.random.default_rng(3), env)
    user = XPositionUser(layout.subgoals, layout.goal, gain=20.0)
    out = episode_of(env, controller, user, 60, start=layout.start, seed=0,
                     expectation=ioda.UserExpectation(history, user_effect(env)), history=history)
    assert 1 <= out["steps"] <= 60 and out["trajectory"].shape == (out["steps"] + 1, 2)
    assert out["n_subgoals"] == 2 and 0 <= out["subgoals_reached"] <= 2
    assert np.isfinite(out["expectation_deviation"])
    assert (out["ood_fraction"] > 0) == (condition == "ioda")
    assert (out["stopped_fraction"] > 0) == (condition == "stop")
    assert (out["ioda_ms_per_step"] > 0) == (condition == "ioda")


# -- training -------------------------------------------------------------------------


def test_train_writes_loadable_zip(tmp_path):
    from stable_baselines3 import SAC

    from ioda.tasks.nav2d.train import train

    out = tmp_path / "p.zip"
    summary = train("return", 0, out, steps=300, eval_freq=150, eval_episodes=2,
                    env_kwargs={"max_steps": 30}, progress=False)
    model = SAC.load(out, device="cpu")
    assert model.predict(np.zeros(4, dtype=np.float32), deterministic=True)[0].shape == (2,)
    assert 0.0 <= summary["best_success"] <= 1.0 and summary["best_step"] in (150, 300)
    assert out.with_suffix(".json").is_file()
    assert not list(tmp_path.glob("*.tmp"))
