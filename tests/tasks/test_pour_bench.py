"""The pour study inside ioda-bench: history, expectation, levels, trials, presets, errors, figures.

The users are tested in test_pour_users.py, the oracles and measures in test_pour_oracles.py,
every plugin on a pour trial in test_pour_plugins.py.
"""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest

import ioda
from ioda.bench.app import run
from ioda.bench.compose import compose
from ioda.bench.configs import user_factory
from ioda.tasks.pour import POLICY_SEEDS, history_path
from ioda.tasks.pour.env import PourEnv, pour_error
from ioda.tasks.pour.figures import still_runs
from ioda.tasks.pour.history import WATCHED_EPISODES, bed_carry, episode_goals, watched_episodes
from ioda.tasks.pour.model import BED_GOAL, BIN_X
from ioda.tasks.pour.stop import SpillWatch
from ioda.tasks.pour.task import Pour, user_effect

CARRY_HISTORY = history_path(0)

FAST = ["task.n_beads=20", "task.max_steps=40", "task.settle_s=0.1", "episodes=1",
        "progress=false", "detector=knn"]
SCALARS = {"pour_error", "bin_1_g", "bin_2_g", "bin_3_g", "bin_4_g", "bin_5_g", "time_on_task",
           "reached_goal", "beads_lost", "beads_in_cup", "still_time", "ood_fraction",
           "stopped_fraction", "ioda_ms_per_step", "expectation_deviation", "error", "tip",
           "level", "policy_seed", "flowers_watered", "top_two_share", "away_m",
           "phase_deviation_m", "path_deviation_m", "tilted_fraction", "behaviour_fraction",
           "tpr_tilted", "fpr_tilted", "tpr_behaviour", "fpr_behaviour", "max_roll_deg",
           "imagined_bed_fraction", "imagined_start_fraction", "trial_cpu_s", "trial_wall_s"}


@pytest.fixture
def cfg_of(tmp_path):
    def make(*overrides):
        return compose("config", ["task=pour", f"cache_dir={tmp_path / 'cache'}", *overrides])

    return make


def read_rows(out) -> list[dict]:
    with open(out / "results.csv") as f:
        return list(csv.DictReader(f))


def prepare(cfg):
    """What ioda-bench does before fitting: the task's setup and the first episode's trial."""
    task = Pour()
    setup = task.setup(cfg.task)
    task.trial(setup, user_factory(cfg), np.random.default_rng(0), seed=0, episode=0)
    return setup


# -- history and expectation ------------------------------------------------------------


@pytest.mark.parametrize("seed", POLICY_SEEDS)
def test_shipped_histories_are_small_float32_and_start_with_the_watched_carries(seed):
    path = history_path(seed)
    assert path.stat().st_size < 2.5e6
    with np.load(path) as raw:
        assert raw["states"].dtype == raw["next_states"].dtype == np.float32
        assert int(raw["policy_seed"]) == seed
    history = ioda.History.load(path)
    assert history.dim == 8
    assert history.n_episodes == 103 and history.next_states is not None
    assert watched_episodes(path) == WATCHED_EPISODES == (0, 1, 2)
    assert np.abs(history.states[:, 3]).max() < np.radians(30)  # D never pours
    np.testing.assert_allclose(episode_goals(path)[0], BED_GOAL, atol=1e-6)
    carry = bed_carry(path)
    times = carry.crossing_times(BIN_X)
    assert np.all(np.diff(times) > 1.5)  # about 3 s from one bin to the next
    assert 10.0 <= carry.times[-1] <= 20.0


def test_w_is_built_from_the_watched_carries_and_the_detector_from_all_of_d(cfg_of):
    setup = prepare(cfg_of(*FAST))
    assert set(np.unique(setup.expectation.history.episode_ids)) == set(WATCHED_EPISODES)
    assert setup.history.n_episodes == 103
    setup = prepare(cfg_of(*FAST, "task.expectation=all"))
    assert setup.expectation.history.n_episodes == 103


def test_expectation_follows_d_and_flags_a_robot_that_stops():
    history = ioda.History.load(CARRY_HISTORY)
    exp = ioda.UserExpectation(history, user_effect)
    bed = np.flatnonzero(history.episode_ids == 0)[5:40]
    s, s_next, a = history.states[bed], history.next_states[bed], history.actions[bed]
    familiar = [exp.deviation(s[i], a[i, 3:], s_next[i]) for i in range(len(s))]
    assert np.median(familiar) < 0.02
    # The same states, but the robot froze: the user expected it to keep moving.
    frozen = s.copy()
    frozen[:, 4:7] = 0.0
    stopped = [exp.deviation(s[i], a[i, 3:], frozen[i]) for i in range(len(s))]
    assert np.median(stopped) > 10 * np.median(familiar)
    w = exp.expected_next_state(s[0], [1.0])
    assert w[3] == pytest.approx(s[0, 3] + 1.5 * 0.05) and w[7] == pytest.approx(1.0)


# -- trial mechanics -------------------------------------------------------------------


def test_spill_watch_holds_while_beads_leave_and_updates_once_per_step():
    env = PourEnv(n_beads=30, task="bed", max_steps=200)
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.3)})
    watch = SpillWatch(env, hold_steps=2)
    flags = []
    for _ in range(60):
        _, _, _, _, info = env.step(np.array([0, 0, 0, 1.0], dtype=np.float32))
        flags.append((watch(None), watch(None), info["spilling"]))
    assert all(a == b for a, b, _ in flags)  # asking twice in a step changes nothing
    spilling = np.array([s for _, _, s in flags])
    held = np.array([a for a, _, _ in flags])
    assert spilling.any() and np.all(held[spilling])  # holds whenever beads left this step
    assert not held[:5].any()


def test_still_runs_measures_each_spell():
    np.testing.assert_allclose(still_runs(np.array([1, 0, 0, 1, 0])), [0, 0.1, 0.1, 0, 0.05])


class NaNAt(gym.Wrapper):
    """Poison the simulation's velocities just before step ``at`` (forces a divergence)."""

    def __init__(self, env, at: int):
        super().__init__(env)
        self.at, self.count = at, 0

    def reset(self, **kwargs):
        self.count = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        self.count += 1
        if self.count == self.at:
            self.env.unwrapped.data.qvel[0] = np.nan
        return self.env.step(action)


def test_a_diverging_simulation_is_recorded_in_the_row(cfg_of, tmp_path, monkeypatch):
    make_env = Pour._env
    monkeypatch.setattr(Pour, "_env", staticmethod(lambda cfg: NaNAt(make_env(cfg), at=10)))
    summary = run(cfg_of("condition=rl", *FAST), tmp_path / "out")
    (row,) = read_rows(tmp_path / "out")
    assert "diverged" in row["error"] and row["steps"] == "9"
    assert summary["errors"] == 1


# -- the bench app ------------------------------------------------------------------------


@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_each_condition_runs_through_the_app_and_writes_complete_results(cfg_of, tmp_path,
                                                                         condition):
    summary = run(cfg_of(f"condition={condition}", "user=reactive", *FAST), tmp_path / "out")
    (row,) = read_rows(tmp_path / "out")
    assert row["task"] == "pour" and row["condition"] == condition and row["error"] == ""
    assert SCALARS <= set(row)
    bins = [float(row[f"bin_{i}_g"]) for i in range(1, 6)]
    assert float(row["pour_error"]) == pytest.approx(pour_error(bins))
    assert float(row["time_on_task"]) == pytest.approx(int(row["steps"]) * 0.05)
    with np.load(tmp_path / "out" / "trajectories.npz") as arrays:
        assert arrays["trajectory_0"].shape == (int(row["steps"]) + 1, 3)
        assert arrays["speed_0"].shape == (int(row["steps"]),)
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert saved["summary"] == summary
    assert (float(row["ood_fraction"]) > 0) == (condition == "ioda")


def test_stop_holds_the_cup_while_beads_pour(cfg_of, tmp_path):
    cfg = cfg_of("condition=stop", "user=reactive", "user.noise=0.0", "user.tip=-1",
                 "task.n_beads=60", "task.max_steps=120", "task.settle_s=0.1", "episodes=1",
                 "progress=false")
    run(cfg, tmp_path / "out")
    (row,) = read_rows(tmp_path / "out")
    with np.load(tmp_path / "out" / "trajectories.npz") as arrays:
        stopped, x = arrays["stopped_0"], arrays["trajectory_0"][:, 0]
    dx = np.abs(np.diff(x))
    assert stopped.sum() >= 5
    # The first stopped step still decelerates; after that the cup stands (x barely moves).
    holding = stopped & np.concatenate([[False], stopped[:-1]])
    assert np.median(dx[holding]) < 1e-3
    assert np.median(dx[~stopped]) > 2e-3  # about 3.5 mm a step at the carry's pace
    assert 0 < float(row["stopped_fraction"]) < 1


@pytest.mark.parametrize("seed", POLICY_SEEDS)
def test_each_policy_seed_runs_with_its_own_history(cfg_of, tmp_path, seed):
    setup = prepare(cfg_of(*FAST, f"task.policy_seed={seed}"))
    assert setup.policy_seed == seed
    np.testing.assert_array_equal(setup.history.states, ioda.History.load(history_path(seed)).states)
    run(cfg_of("condition=rl", *FAST, f"task.policy_seed={seed}"), tmp_path / "out")
    (row,) = read_rows(tmp_path / "out")
    assert row["policy_seed"] == str(seed) and row["level"] == "study"


def test_a_level_caps_the_roll_in_a_trial(cfg_of, tmp_path):
    run(cfg_of("condition=rl", "user=reactive", "task.level=tilt45", *FAST[:-1]), tmp_path / "out")
    (row,) = read_rows(tmp_path / "out")
    assert row["level"] == "tilt45" and 20 < float(row["max_roll_deg"]) <= 50.0
    assert row["beads_in_cup"] == "20"


def test_the_watched_carry_is_replayed_whatever_the_cup_does(cfg_of, tmp_path):
    overrides = ["condition=rl", "task.carry=watched", "task.n_beads=0", "task.max_steps=1200",
                 "task.settle_s=0.05", "episodes=1", "progress=false"]
    run(cfg_of(*overrides), tmp_path / "out")
    (row,) = read_rows(tmp_path / "out")
    assert float(row["phase_deviation_m"]) < 0.005 and row["reached_goal"] == "True"
    carry = bed_carry(CARRY_HISTORY)
    assert float(row["time_on_task"]) == pytest.approx(carry.times[-1], abs=0.1)
    assert float(row["behaviour_fraction"]) > 0.3  # the policy would have reacted to the tilt


@pytest.mark.parametrize("experiment", ["paper_pour", "pour_strategies", "leaderboard_pour",
                                        "leaderboard_pour_ci"])
def test_pour_presets_compose_and_sweep_the_policy_seeds(experiment):
    cfg = compose("config", [f"+experiment={experiment}"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert cfg.task.name == "pour" and str(cfg.hydra.mode) == "RunMode.MULTIRUN"
    assert "task.policy_seed" in params
    if experiment in ("paper_pour", "pour_strategies"):
        assert cfg.detector.name == "deep_svdd" and cfg.metric.name == "l1" and cfg.metric.axes is None
        assert params["condition"] == "rl,stop,ioda" and params["task.policy_seed"] == "0,1,2"
        assert cfg.episodes >= 20


def test_a_missing_policy_or_history_names_the_command(cfg_of, tmp_path):
    with pytest.raises(ioda.IODAError, match="python -m ioda.tasks.pour.train"):
        run(cfg_of(f"task.policy={tmp_path / 'none.zip'}", *FAST), tmp_path / "a")
    with pytest.raises(ioda.IODAError, match="python -m ioda.tasks.pour.history"):
        run(cfg_of(f"task.history={tmp_path / 'none.npz'}", *FAST), tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_history_of_the_wrong_dimension_is_refused(cfg_of, tmp_path):
    path = ioda.History(np.zeros((10, 3))).save(tmp_path / "h.npz")
    with pytest.raises(ioda.IODAError, match="dimension 3, but pour observations have 8"):
        run(cfg_of(f"task.history={path}", *FAST), tmp_path / "out")


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("task.n_beads=5000", "does not fit in the cup"),
        ("task.bin_x=[0.0,0.1]", "overlap"),
        ("task.bin_x=[0.0,0.7]", "never reaches bin"),
        ("task.n_beads=-3", "n_beads"),
        ("user=x_position", "task 'pour' has no user 'x_position'.*pour users: expectation, "
                            "expectation_upright, expectation_wait, reactive, reactive_late, "
                            "reactive_upright"),
        ("task.level=tilt200", "task.level='tilt200' is unknown; use one of study, tilt10"),
        ("task.policy_seed=9", "task.policy_seed=9 has no shipped policy; shipped seeds: 0, 1, 2"),
        ("task.expectation=guess", "task.expectation='guess' is unknown; use one of watched, all"),
        ("task.carry=teleport", "task.carry='teleport' is unknown; use one of policy, watched"),
        ("user.pour_s=0", "pour_s must be > 0, got 0"),
        ("+user.pour_angle=80", "unexpected keyword argument 'pour_angle'"),
        ("user.tip=2", "user.tip=2 is unknown"),
        ("user=reactive", None),
    ],
)
def test_bad_task_or_user_settings_fail_in_prepare(cfg_of, tmp_path, override, match):
    cfg = cfg_of(*FAST, override)
    if match is None:  # the control: this one is fine
        assert prepare(cfg).crossing_times.shape == (5,)
        return
    with pytest.raises(ioda.IODAError, match=match):
        prepare(cfg)


def test_a_bad_user_key_is_a_hydra_error(cfg_of):
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException, match="pour_angle"):
        cfg_of("user.pour_angle=80")


# -- figures -------------------------------------------------------------------------------


def test_figures_cli_draws_both_pictures(cfg_of, tmp_path):
    from ioda.tasks.pour.figures import main

    for condition in ("rl", "stop"):
        run(cfg_of(f"condition={condition}", *FAST), tmp_path / "sweep" / condition)
    assert main([str(tmp_path / "sweep"), "--out", str(tmp_path / "fig")]) == 0
    for name in ("pour_trajectories.png", "pour_performance.png", "pour_bins.png"):
        assert (tmp_path / "fig" / name).stat().st_size > 10_000


def test_the_study_reports_which_of_the_papers_results_hold(tmp_path):
    import pandas as pd

    from ioda.tasks.pour.study import write_study

    rng = np.random.default_rng(0)
    rows = []
    for condition, error, time_s, share, away in (("rl", 300, 30, 0.5, 0.2), ("stop", 200, 40, 0.9, 0.0),
                                                  ("ioda", 100, 15, 0.45, 0.0)):
        for k in range(24):
            rows.append({"task": "pour", "level": "study", "user": "expectation", "condition": condition,
                         "policy_seed": k % 3, "pour_error": error + rng.normal(0, 20),
                         "time_on_task": time_s + rng.normal(0, 2), "top_two_share": share,
                         "away_m": away, "flowers_watered": 3,
                         "phase_deviation_m": error / 1000 + rng.normal(0, 0.01),
                         "expectation_deviation": rng.normal(0.1, 0.01), "error": ""})
    frame = pd.DataFrame(rows)
    frame.loc[frame["condition"] == "rl", "away_m"] = 0.0  # RL does not move away here
    md, csv = write_study(frame, tmp_path)
    tests = pd.read_csv(csv).set_index("claim")
    assert tests.loc["H2: pour error IODA < RL", "verdict"] == "holds"
    assert tests.loc["H2: pour error STOP < RL", "verdict"] == "holds"
    assert tests.loc["STOP: one or two flowers (top-two share IODA < STOP)", "verdict"] == "holds"
    assert tests.loc["RL moves away from the user (away IODA < RL)", "verdict"] == "not shown"
    assert tests.loc["H3: pour error rises with the deviation from the watched carry",
                     "verdict"] == "holds"
    assert tests.loc["H2: pour error IODA < RL", "bf10"] > 100
    text = md.read_text()
    assert "| ioda | 24 |" in text and "CI policy seeds" in text


def test_the_study_breaks_each_conditions_error_down_by_tip_seed_and_bins(tmp_path):
    import pandas as pd

    from ioda.tasks.pour.study import write_study

    rows = []
    for condition, grams in (("rl", [0, 0, 0, 0, 0]), ("ioda", [60, 50, 40, 30, 20])):
        for k in range(6):
            tip = 1.0 if k % 2 else -1.0
            bins = list(grams) if k < 4 else [*grams[:4], 0]  # two trials miss the last bin
            rows.append({"task": "pour", "level": "study", "user": "reactive",
                         "condition": condition, "policy_seed": k % 3, "tip": tip,
                         "pour_error": 340.0 - sum(min(b, 68) for b in bins) + 10 * tip,
                         "beads_lost": 100 if condition == "rl" else 20,
                         **{f"bin_{i + 1}_g": b for i, b in enumerate(bins)},
                         "flowers_watered": sum(b >= 34 for b in bins),
                         "time_on_task": 20.0, "trial_wall_s": 10.0 if k else 40.0, "error": ""})
    md, _ = write_study(pd.DataFrame(rows), tmp_path)
    table = md.read_text().split("by tip")[1]
    ioda = next(line for line in table.splitlines() if line.startswith("| ioda"))
    cells = [c.strip() for c in ioda.strip("|").split("|")]
    assert cells[1] == "-1: 137, 1: 157"  # (130 + 130 + 150) / 3 and (150 + 150 + 170) / 3
    assert cells[3] == "20"
    assert cells[4] == "4 of 6" and cells[5] == "0 of 6"  # bins 4 and 5 below half a target
    assert cells[6] == "1.33x (slowest 0.50x)"


# -- slow ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_one_full_trial_with_every_bead(cfg_of, tmp_path):
    run(cfg_of("condition=ioda", "user=expectation", "episodes=1", "progress=false"),
        tmp_path / "out")
    (row,) = read_rows(tmp_path / "out")
    assert row["error"] == "" and int(row["steps"]) <= 1200
    grams = sum(float(row[f"bin_{i}_g"]) for i in range(1, 6))
    assert int(row["beads_in_cup"]) < 200  # the user poured
    # Every bead is in a bin, on the floor, in the cup, or still on its way down.
    assert grams / 2 + int(row["beads_lost"]) + int(row["beads_in_cup"]) <= 200
    assert float(row["pour_error"]) == pytest.approx(
        pour_error([float(row[f"bin_{i}_g"]) for i in range(1, 6)]))


@pytest.mark.slow
@pytest.mark.parametrize(("user", "most_g"), [("expectation", 80.0), ("reactive", 120.0)])
def test_each_user_pours_well_when_the_robot_carries_as_it_expects(cfg_of, tmp_path, user, most_g):
    # The watched carry replayed (task.carry=watched): the carry both users expect. A random
    # user pours nothing in time (340 g); the study-pace floor of the old 3 s carry was 136 g.
    run(cfg_of("condition=rl", "task.carry=watched", f"user={user}", "episodes=4", "progress=false"),
        tmp_path / "out")
    rows = read_rows(tmp_path / "out")
    assert np.mean([float(r["pour_error"]) for r in rows]) < most_g
    assert all(r["reached_goal"] == "True" for r in rows)

