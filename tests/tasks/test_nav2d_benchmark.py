"""nav2d as a benchmark: levels, policy seeds, the continuous score, oracle labels,
baselines that must lose, the independent expectation, the leaderboard presets."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ioda
from ioda.bench.app import run
from ioda.bench.compose import compose
from ioda.core.dynamics import PhaseExpectation
from ioda.core.policy_files import load_sac_actor
from ioda.tasks.nav2d import POLICY_SEEDS, VARIANTS, history_path, policy_path
from ioda.tasks.nav2d.env import Nav2DEnv
from ioda.tasks.nav2d.levels import LEVELS, get_level
from ioda.tasks.nav2d.score import optimal_steps, progress, score
from ioda.tasks.nav2d.task import Nav2D, phase, user_effect
from ioda.tasks.nav2d.train import ENV_KWARGS, SETUP
from ioda.tasks.nav2d.users import sample_subgoals


def cfg_of(*overrides):
    return compose("config", ["progress=false", "cache_dir=null", *overrides])


# -- levels -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(LEVELS))
def test_every_level_lays_out_its_subgoals_at_its_distance(name):
    level = get_level(name)
    env = Nav2DEnv(plane=level.plane)
    for seed in range(40):
        layout = sample_subgoals(np.random.default_rng(seed), env, n=level.n_subgoals,
                                 margin=level.margin)
        beyond = np.abs(layout.subgoals[:, 0]) - env.workspace_high[0]
        assert len(beyond) == level.n_subgoals
        assert np.all((beyond >= level.margin[0]) & (beyond <= level.margin[1]))
        assert np.all(np.abs(layout.subgoals) <= env.plane) and env.in_workspace(layout.goal)


def test_an_unknown_level_lists_the_levels():
    with pytest.raises(ioda.IODAError, match="unknown nav2d level 'hard'; available: near, mid"):
        get_level("hard")


def test_a_level_axis_set_in_the_config_overrides_the_level():
    task = Nav2D()
    setup = task.setup(cfg_of("task.level=far", "task.n_subgoals=0", "task.history_rollouts=3").task)
    assert setup.n_subgoals == 0 and setup.margin == LEVELS["far"].margin
    assert setup.history.n_episodes == 3
    sparse = task.setup(cfg_of("task.level=sparse").task)
    assert sparse.history.n_episodes == LEVELS["sparse"].history_rollouts
    with pytest.raises(ioda.IODAError, match="subgoal_margin"):
        task.setup(cfg_of("task.subgoal_margin=[0.5,0.2]").task)


# -- the continuous score ---------------------------------------------------------------


def test_optimal_steps_by_hand():
    # x must reach 0.88 at 0.05 a step: 18 steps; then y to 0.88 of 1.0 from y = 0: 18 more
    assert optimal_steps((0.0, 0.0), [(1.0, 0.0)], [0.12], 0.05) == 18
    assert optimal_steps((0.0, 0.0), [(1.0, 0.0), (0.9, 1.0)], [0.12, 0.12], 0.05) == 36


def test_progress_counts_reached_targets_and_the_way_to_the_next():
    path = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.5)]
    targets, radii = [(1.05, 0.0), (1.0, 1.1)], [0.1, 0.1]
    # the first reached at step 1; the second was 1.0 - 0.1 away then, 0.5 at best
    assert progress(path, targets, radii, reached=1) == pytest.approx((1 + 0.5) / 2)
    assert progress(path, targets, radii, reached=2) == 1.0
    assert progress([(0.0, 0.0), (-1.0, 0.0)], [(1.1, 0.0)], [0.1], reached=0) == 0.0


def test_score_is_progress_scaled_by_time_against_the_optimum():
    assert score(1.0, 100, 100) == 1.0 and score(1.0, 50, 100) == 1.0
    assert score(1.0, 200, 100) == 0.5 and score(0.5, 400, 100) == 0.125


# -- the shipped policies and histories -------------------------------------------------


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_shipped_policy_was_trained_with_the_one_setup(variant):
    for seed in POLICY_SEEDS:
        path = policy_path(variant, seed)
        assert path.stat().st_size < 300_000 and history_path(variant, seed).stat().st_size < 1e6
        record = json.loads(path.with_suffix(".json").read_text())
        assert record["seed"] == seed and record["steps"] == SETUP["steps"]
        assert record["net_arch"] == list(SETUP["net_arch"]) and record["n_envs"] == SETUP["n_envs"]
        assert record["env_kwargs"] == {"variant": variant, **ENV_KWARGS[variant]}


def test_policy_seed_selects_a_policy_and_its_own_history():
    a = Nav2D().setup(cfg_of("task.policy_seed=0").task)
    b = Nav2D().setup(cfg_of("task.policy_seed=1").task)
    obs = np.array([[0.3, -1.0, 0.0, 1.0]])
    assert not np.array_equal(a.history.states[:50], b.history.states[:50])
    assert not np.allclose(a.policy(obs), b.policy(obs))
    assert (a.policy_seed, b.policy_seed) == (0, 1)
    with pytest.raises(ioda.IODAError, match="python -m ioda.tasks.nav2d.history"):
        Nav2D().setup(cfg_of("task.policy_seed=9").task)


# -- oracle labels, baselines -----------------------------------------------------------


@pytest.fixture(scope="module")
def far_runs(tmp_path_factory):
    """One episode each of rl, never, always and knn at the far level, policy seed 0."""
    out = tmp_path_factory.mktemp("far")
    runs = {}
    for name, over in (("rl", ["condition=rl"]), ("never", ["detector=never"]),
                       ("always", ["detector=always"]), ("knn", ["detector=knn"])):
        cfg = cfg_of("task.level=far", "episodes=2", *over)
        run(cfg, out / name)
        with np.load(out / name / "trajectories.npz") as arrays:
            runs[name] = {k: arrays[k] for k in arrays}
        runs[name]["summary"] = json.loads((out / name / "summary.json").read_text())["summary"]
    return runs


def test_never_reproduces_the_unaltered_policy(far_runs):
    for i in range(2):
        np.testing.assert_array_equal(far_runs["never"][f"trajectory_{i}"],
                                      far_runs["rl"][f"trajectory_{i}"])
    assert far_runs["never"]["summary"]["flagged_fraction"] == 0.0


def test_always_flags_every_step_and_scores_at_chance(far_runs):
    summary = far_runs["always"]["summary"]
    assert summary["flagged_fraction"] == 1.0 and summary["ood_fraction"] == 1.0
    assert summary["auroc_outside"] == 0.5 and summary["tpr_outside"] == 1.0
    assert summary["fpr_outside"] == 1.0


def test_the_outside_label_is_the_workspace_test_of_each_state_the_detector_saw(far_runs):
    env = Nav2DEnv()
    for i in range(2):
        states = far_runs["knn"][f"trajectory_{i}"][:-1]
        labels = far_runs["knn"][f"oracle_outside_{i}"]
        assert labels.shape == far_runs["knn"][f"detector_score_{i}"].shape
        assert labels.tolist() == [not env.in_workspace(s) for s in states]
        assert labels.any()  # the user took the robot outside
    assert 0.5 < far_runs["knn"]["summary"]["auroc_outside"] <= 1.0


def test_the_behaviour_label_compares_the_policy_with_itself_at_the_nearest_state():
    setup = Nav2D().setup(cfg_of("task.level=far").task)
    inside = setup.history.states[:20]  # states of D are their own nearest state
    assert not Nav2D.behaviour_changes(setup, inside).any()
    far = np.array([[2.6, -1.0, 0.0, 1.5], [-2.6, 1.0, 0.0, -1.5], [0.0, 0.0, 0.0, 1.0]])
    near = setup.history.states[setup.nearest.query(far, p=1)[1]]
    gap = np.abs(setup.policy(far)[:, 1] - setup.policy(near)[:, 1])
    assert Nav2D.behaviour_changes(setup, far).tolist() == (gap > 0.25).tolist()


# -- the independent expectation --------------------------------------------------------


def test_phase_expectation_ignores_where_the_user_took_the_robot():
    history = ioda.History.load(history_path("leave_penalty", 0)).first_episodes(100)
    W = PhaseExpectation(history, user_effect(Nav2DEnv()), features=phase)
    states = np.array([[x, -1.0, 0.0, 1.0] for x in (0.0, 1.5, 2.9)])
    delta = W.expected_displacement(states)
    np.testing.assert_allclose(delta, delta[:1].repeat(3, 0))
    assert delta[0, 1] > 0.04  # the goal is ahead: y keeps moving toward it, near full speed
    # on D's own transitions it predicts y's displacement closely
    pred = W.expected_displacement(history.states[:500])
    err = np.abs(pred[:, 1] - (history.next_states[:500, 1] - history.states[:500, 1]))
    assert err.mean() < 0.01


def test_flagging_every_state_fools_only_the_nearest_neighbour_expectation(tmp_path):
    cfg = cfg_of("task.level=sparse", "episodes=2", "detector=always")
    summary = run(cfg, tmp_path / "always")
    assert summary["nn_expectation_deviation"] < 1e-6  # circular: W is what IODA projects to
    assert summary["expectation_deviation"] > 1e-4  # no free zero from the independent W


# -- presets ----------------------------------------------------------------------------


@pytest.mark.parametrize("preset", ["leaderboard_nav2d", "leaderboard_nav2d_ci", "paper_nav2d"])
def test_benchmark_presets_sweep_levels_variants_and_policy_seeds(preset):
    cfg = compose("config", [f"+experiment={preset}"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert {"task.level", "task.variant", "task.policy_seed"} <= set(params)
    assert cfg.metric.name == "l1" and cfg.search.name == "kdtree"
    if preset.startswith("leaderboard"):
        assert params["detector"] == "glob(*)" and cfg.condition.name == "ioda"


def test_baseline_detectors_are_registered_like_any_detector():
    assert {"never", "always"} <= set(ioda.registry("detector"))
    X = np.random.default_rng(0).normal(size=(50, 4))
    never = ioda.create("detector", "never").fit(X)
    always = ioda.create("detector", "always").fit(X)
    far = np.full((3, 4), 1e6)
    assert not never.predict(far).any() and always.predict(X).all()


def test_shipped_policies_load_without_unpickling():
    for variant in VARIANTS:
        actor = load_sac_actor(policy_path(variant, POLICY_SEEDS[-1]))
        assert actor(np.zeros(4)).shape == (2,)
