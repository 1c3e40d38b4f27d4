"""The known-quality detectors: the task's oracle label, wrong on exactly the drawn states."""

import ioda
import numpy as np
import pytest
from ioda.testing import parametrize_with_checks
from omegaconf import OmegaConf

from ioda_known_quality import (
    DETECTORS,
    QUALITIES,
    REGIONAL,
    Known90,
    Known100,
    KnownQuality,
    Regional90,
    draws,
)

RNG = np.random.default_rng(0)
# nav2d states [x, y, goal_x, goal_y] over its plane, about half outside the workspace.
STATES = np.column_stack([RNG.uniform(-1.5, 1.5, 20_000), RNG.uniform(-3, 3, 20_000),
                          RNG.uniform(-0.5, 0.5, 20_000), RNG.uniform(-2.5, 2.5, 20_000)])
D = STATES[np.all(np.abs(STATES[:, :2]) <= (0.5, 2.5), axis=1)][:500]


def outside(states):
    return ~np.all(np.abs(states[:, :2]) <= (0.5, 2.5), axis=1)


@parametrize_with_checks([*DETECTORS, *REGIONAL])
def test_known_quality_meets_the_contract(check):
    check()


def test_installed_package_registers_each_quality_by_name():
    registry = ioda.registry("detector")
    assert [registry[f"known{q}"] for q in QUALITIES] == list(DETECTORS)
    assert [registry[f"regional{q}"] for q in QUALITIES[1:]] == list(REGIONAL)
    assert "known" not in registry  # the generic class is not a leaderboard entry


def test_known100_is_nav2d_outside_label():
    flags = Known100().fit(D).predict(STATES)
    assert outside(STATES).mean() > 0.3
    assert np.array_equal(flags, outside(STATES))


@pytest.mark.parametrize("cls", DETECTORS)
def test_flags_agree_with_the_label_on_q_of_states_with_errors_of_both_kinds(cls):
    det = cls().fit(D)
    flags, truth = det.predict(STATES), outside(STATES)
    q = det.quality
    assert abs((flags == truth).mean() - q) < 0.01
    assert abs(flags[truth].mean() - q) < 0.015          # TPR: misses are 1 - q
    assert abs(flags[~truth].mean() - (1 - q)) < 0.015   # FPR: false alarms are 1 - q


def test_a_better_detector_is_wrong_on_a_subset_of_a_worse_ones_states():
    truth = outside(STATES)
    wrong = {q: cls().fit(D).predict(STATES) != truth
             for q, cls in zip(QUALITIES, DETECTORS, strict=True)}
    for better, worse in zip(QUALITIES, QUALITIES[1:], strict=False):
        assert not (wrong[better] & ~wrong[worse]).any()
        assert wrong[worse].sum() > wrong[better].sum()


def test_which_states_are_wrong_depends_on_the_state_and_seed_only():
    det = Known90().fit(D)
    order = RNG.permutation(len(STATES))
    assert np.array_equal(det.predict(STATES)[order], det.predict(STATES[order]))
    one_by_one = np.array([det.predict(s)[0] for s in STATES[:200]])
    assert np.array_equal(one_by_one, det.predict(STATES[:200]))
    assert np.array_equal(det.predict(STATES), Known90().fit(D[:50]).predict(STATES))
    other = Known90(seed=1).fit(D).predict(STATES)
    assert (other != det.predict(STATES)).mean() > 0.1


def test_a_cell_shares_one_draw():
    base = np.array([[0.21, 1.33, 0.05, -2.0]])
    near = base + np.array([[0.05, 0.05, 0.05, 0.05]])  # the same 0.5 cell
    assert draws(base, 0, cell=0.5) == draws(near, 0, cell=0.5)
    assert draws(base, 0) != draws(near, 0)
    u = draws(STATES, 0, cell=0.5)
    assert 0 <= u.min() and u.max() < 1 and len(np.unique(u)) < len(u) / 10


def test_draws_are_uniform():
    u = draws(STATES, 3)
    assert np.histogram(u, bins=10, range=(0, 1))[0].min() > 0.9 * len(u) / 10


def test_pour_label_is_tilted_beyond_the_largest_roll_of_the_history():
    from ioda.tasks.pour.oracle import ROLL

    history = np.zeros((100, 8))
    history[:, ROLL] = np.linspace(-0.3, 0.2, 100)
    states = np.zeros((4, 8))
    states[:, ROLL] = [0.0, 0.29, 0.31, -0.5]
    assert Known100().fit(history).predict(states).tolist() == [False, False, True, True]


@pytest.mark.parametrize(("params", "message"), [
    ({"quality": 1.5}, r"quality=1.5 must be a number in \[0, 1\]"),
    ({"seed": -1}, "seed=-1 must be a non-negative integer"),
    ({"cell": 0}, "cell=0 must be a positive size or None"),
    ({"label": "reacher"}, "unknown label 'reacher'; available: auto, nav2d_outside"),
    ({"label": "pour_tilted"}, "applies to 8-dimensional states, but the history's have 4"),
])
def test_bad_parameters_are_errors_naming_the_value(params, message):
    with pytest.raises(ioda.IODAError, match=message):
        KnownQuality(**params).fit(D)


def test_auto_label_refuses_a_state_dimension_no_task_has():
    with pytest.raises(ioda.IODAError, match="label='auto' knows no task with 3-dimensional"):
        Known90().fit(np.zeros((10, 3)))


def test_in_a_nav2d_run_known100_flags_exactly_the_tasks_outside_steps():
    from ioda.core.controller import Controller
    from ioda.core.episode import run_episode
    from ioda.core.wrapper import PartitionedControl
    from ioda.tasks.nav2d.task import Nav2D
    from ioda.tasks.nav2d.users import XPositionUser

    task = Nav2D()
    cfg = OmegaConf.load(Nav2D.conf_dir / "task.yaml")
    cfg.level = "mid"
    setup = task.setup(cfg)
    step = ioda.build(setup.history, "known100", "l1", "kdtree")
    controller = Controller(setup.policy, setup.partition, "ioda", ioda=step)
    env = PartitionedControl(setup.env, controller)
    for episode in range(2):
        trial = task.trial(setup, XPositionUser, np.random.default_rng([0, episode]), seed=0,
                           episode=episode)
        record = run_episode(env, trial.user, setup.max_steps, seed=trial.reset_seed,
                             options=trial.reset_options, succeeded=trial.succeeded)
        row = task.results(setup, trial, record)
        assert row["oracle_outside"].any() and not row["oracle_outside"].all()
        assert np.array_equal(record.ood, row["oracle_outside"])


def test_in_a_pour_run_known100_flags_exactly_the_tasks_tilted_steps(tmp_path):
    from ioda.bench.app import run
    from ioda.bench.compose import compose

    cfg = compose("config", ["task=pour", "condition=ioda", "detector=known100", "episodes=1",
                             "progress=false", "cache_dir=null"])
    run(cfg, tmp_path)
    with np.load(tmp_path / "trajectories.npz") as arrays:
        tilted, ood = arrays["oracle_tilted_0"], arrays["ood_0"]
    assert tilted.any() and not tilted.all()
    assert np.array_equal(ood, tilted)


def test_regional_errors_come_in_cells_at_the_same_rate():
    det = Regional90().fit(D)
    assert det.cell == 0.25 and det.quality == 0.9
    flags, truth = det.predict(STATES), outside(STATES)
    assert abs((flags == truth).mean() - 0.9) < 0.03
    corners = np.floor(STATES[:2000] / 0.25) * 0.25
    a, b = corners + 0.01, corners + 0.24  # two states of each cell
    wrong_a, wrong_b = det.predict(a) != outside(a), det.predict(b) != outside(b)
    assert wrong_a.any() and np.array_equal(wrong_a, wrong_b)
