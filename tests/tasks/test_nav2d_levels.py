"""nav2d's unseen_goals level (benign OOD), the policy-is-wrong oracle and the intervention cost."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import ioda
from ioda.bench.app import run
from ioda.bench.compose import compose
from ioda.core.policy_files import load_sac_actor
from ioda.tasks.nav2d import VARIANTS, history_path, policy_path
from ioda.tasks.nav2d.env import WORKSPACE, Nav2DEnv, outside_workspace
from ioda.tasks.nav2d.levels import LEVELS, within_goal_band
from ioda.tasks.nav2d.task import Nav2D, wrong_commands


def cfg_of(*overrides):
    return compose("config", ["progress=false", "cache_dir=null", *overrides])


def goals_y(history):
    _, first = np.unique(history.episode_ids, return_index=True)
    return history.states[first, 3]


# -- the outside label ------------------------------------------------------------------


def test_outside_workspace_is_the_envs_own_test_edges_included():
    env = Nav2DEnv()
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(-1, 1, 500), rng.uniform(-3, 3, 500),
                              np.zeros(500), np.zeros(500)])
    edges = np.array([[0.5, 2.5, 0, 0], [-0.5, -2.5, 0, 0], [0.5000001, 0, 0, 0],
                      [0, -2.5000001, 0, 0]])
    states = np.vstack([states, edges]).astype(np.float32).astype(np.float64)
    expected = [not env.in_workspace(s) for s in states]
    assert outside_workspace(states).tolist() == expected == env.outside(states).tolist()
    assert outside_workspace(edges).tolist() == [False, False, True, True]
    assert Nav2DEnv(workspace=(1.0, 2.0)).outside([[0.8, 0.0, 0, 0]]).tolist() == [False]
    assert WORKSPACE == (0.5, 2.5)


# -- D restricted to goals near the lane's middle -----------------------------------------


def test_the_goal_band_keeps_whole_rollouts_whose_goal_lies_within_it():
    history = ioda.History.load(history_path("leave_penalty", 0))
    kept = within_goal_band(history, 1.0)
    assert np.all(np.abs(goals_y(kept)) <= 1.0)
    inside = np.abs(goals_y(history)) <= 1.0
    assert kept.n_episodes == inside.sum() and 0.3 < inside.mean() < 0.5
    for episode in np.unique(kept.episode_ids)[:20]:  # whole rollouts, rows in order
        np.testing.assert_array_equal(kept.states[kept.episode_ids == episode],
                                      history.states[history.episode_ids == episode])
    np.testing.assert_array_equal(kept.actions, history.actions[np.isin(
        history.episode_ids, np.unique(kept.episode_ids))])


@pytest.mark.parametrize(("band", "message"), [
    (0, r"task.history_goal_band \(or null\) must be a finite number > 0, got 0"),
    (-1.0, "must be a finite number > 0, got -1.0"),
    (1e-9, r"keeps no rollout of D: its goals' \|y\| runs from"),
])
def test_a_bad_goal_band_is_an_error_naming_it(band, message):
    history = ioda.History.load(history_path("return", 0)).first_episodes(30)
    with pytest.raises(ioda.IODAError, match=message):
        within_goal_band(history, band)


def test_unseen_goals_level_watches_only_goals_near_the_middle_and_the_key_overrides_it():
    task = Nav2D()
    level = LEVELS["unseen_goals"]
    setup = task.setup(cfg_of("task.level=unseen_goals").task)
    assert (setup.n_subgoals, setup.margin) == (level.n_subgoals, level.margin)
    assert np.all(np.abs(goals_y(setup.history)) <= level.history_goal_band)
    assert setup.history.n_episodes > 150  # not sparse: only the goals are missing
    wider = task.setup(cfg_of("task.level=unseen_goals", "task.history_goal_band=2.0").task)
    assert wider.history.n_episodes > setup.history.n_episodes
    mid = task.setup(cfg_of("task.level=mid").task)
    assert len(mid.history) == len(ioda.History.load(history_path("leave_penalty", 0)))
    banded = task.setup(cfg_of("task.level=mid", "task.history_goal_band=1.0").task)
    assert banded.history.n_episodes == setup.history.n_episodes


@pytest.mark.parametrize("variant", VARIANTS)
def test_heading_for_an_unseen_goal_the_policy_is_right_and_its_projection_wrong(variant):
    # The premise of the level: a state on the way to a goal beyond the band is outside D,
    # the unaltered policy still heads for the goal, and the nearest state of D (whose
    # goal is nearer the middle) makes it head back or stop.
    setup = Nav2D().setup(cfg_of(f"task.variant={variant}", "task.level=unseen_goals").task)
    states = np.array([[x, y, gx, sign * 2.2] for sign in (1, -1) for x in (-0.3, 0.0, 0.3)
                       for y in (sign * 1.3, sign * 1.6) for gx in (-0.2, 0.2)])
    real = np.asarray(setup.policy(states), dtype=np.float64)
    assert not wrong_commands(setup.env, states, real).any()
    _, index = setup.nearest.query(states, k=1, p=1)
    nearest = setup.history.states[index]
    projected = np.asarray(setup.policy(nearest), dtype=np.float64)
    assert wrong_commands(setup.env, states, projected).mean() > 0.9


# -- the policy-is-wrong oracle -----------------------------------------------------------


def test_wrong_commands_by_hand():
    env = Nav2DEnv()
    states = np.array([[0.0, 0.0, 0.0, 1.0]] * 4 + [[0.0, 0.0, 0.0, 0.08]] * 3)
    vy = np.array([1.0, 0.6, 0.4, -1.0,   # goal far above: about full speed up is right
                   0.6, 0.0, -1.0])       # goal 0.08 above: y is level with it, keep it so
    commands = np.column_stack([np.zeros(7), vy])
    assert wrong_commands(env, states, commands).tolist() == [
        False, False, True, True, False, False, True]
    # only the y command counts: the user drives x
    commands[:, 0] = -1.0
    assert wrong_commands(env, states, commands, tolerance=0.7).tolist() == [
        False, False, False, True, False, False, True]


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_policy_is_right_on_nearly_every_state_of_its_own_history(variant):
    history = ioda.History.load(history_path(variant, 0))
    policy = load_sac_actor(policy_path(variant, 0))
    commands = np.asarray(policy(history.states), dtype=np.float64)
    assert wrong_commands(Nav2DEnv(variant), history.states, commands).mean() < 0.03


# -- the intervention cost ----------------------------------------------------------------


@pytest.fixture(scope="module")
def unseen_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("unseen")
    runs = {}
    for name in ("never", "always"):
        cfg = cfg_of("task.level=unseen_goals", "episodes=3", f"detector={name}")
        run(cfg, out / name)
        with np.load(out / name / "trajectories.npz") as arrays:
            runs[name] = {k: arrays[k] for k in arrays}
        runs[name]["rows"] = pd.read_csv(out / name / "results.csv")
    return runs


def test_intervention_cost_is_the_share_of_steps_projected_where_the_policy_was_right(unseen_runs):
    for arrays in unseen_runs.values():
        for i, row in arrays["rows"].iterrows():
            ood, wrong = arrays[f"ood_{i}"], arrays[f"oracle_wrong_{i}"]
            assert len(wrong) == len(ood) == row["steps"]
            assert row["intervention_cost"] == pytest.approx(np.mean(ood & ~wrong))
    assert (unseen_runs["never"]["rows"]["intervention_cost"] == 0).all()
    always = unseen_runs["always"]["rows"]
    assert always["intervention_cost"].min() > 0.5  # the policy was right on most steps
    assert "auroc_wrong" in always and always["positive_wrong"].iloc[0] < 0.5


def test_on_unseen_goals_always_loses_to_never(unseen_runs):
    # Three episodes of policy seed 0 (leave_penalty), where the unaltered policy copes.
    never, always = (unseen_runs[n]["rows"] for n in ("never", "always"))
    assert never["success"].all()
    assert always["score"].mean() < never["score"].mean() - 0.2


# -- presets ------------------------------------------------------------------------------


def test_the_leaderboard_presets_include_unseen_goals_and_the_ci_one_inherits_the_full():
    full = compose("config", ["+experiment=leaderboard_nav2d"], return_hydra_config=True)
    ci = compose("config", ["+experiment=leaderboard_nav2d_ci"], return_hydra_config=True)
    levels = full.hydra.sweeper.params["task.level"].split(",")
    assert set(levels) == set(LEVELS) and "unseen_goals" in ci.hydra.sweeper.params["task.level"]
    for key in ("detector", "task.variant"):
        assert ci.hydra.sweeper.params[key] == full.hydra.sweeper.params[key]
    assert (ci.metric.name, ci.search.name, ci.condition.name) == ("l1", "kdtree", "ioda")
    assert ci.episodes < full.episodes
