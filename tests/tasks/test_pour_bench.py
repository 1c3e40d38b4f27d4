"""The pour study inside ioda-bench: history, users, expectation, levels, oracles, trials, figures."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest
from hydra import compose, initialize_config_module

import ioda
from ioda.bench.app import run
from ioda.bench.configs import register_plugin_configs, user_factory
from ioda.core.controller import Controller
from ioda.tasks.pour import POLICY_SEEDS, history_path
from ioda.tasks.pour.env import PourEnv, pour_error
from ioda.tasks.pour.figures import still_runs
from ioda.tasks.pour.history import WATCHED_EPISODES, bed_carry, episode_goals, watched_episodes
from ioda.tasks.pour.model import BED_GOAL, BIN_X
from ioda.tasks.pour.stop import SpillWatch
from ioda.tasks.pour.task import PARTITION, Pour, PourSetup, user_effect
from ioda.tasks.pour.users import ExpectationUser, ReactiveUser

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
    register_plugin_configs()

    def make(*overrides):
        with initialize_config_module("ioda.conf", version_base="1.3"):
            return compose("config", overrides=["task=pour", f"cache_dir={tmp_path / 'cache'}",
                                                *overrides])

    return make


def read_rows(out) -> list[dict]:
    with open(out / "results.csv") as f:
        return list(csv.DictReader(f))


class StillPolicy:
    """The robot holds the cup where it is (all velocities zero)."""

    def __call__(self, obs):
        return np.zeros(4)


def pour_in_place(user, n_beads=60, steps=60, x=0.0):
    """Hold the cup still over ``x`` while ``user`` rolls the wrist; the trial's result."""
    env = PourEnv(n_beads=n_beads, task="bed", max_steps=steps + 20)
    env.reset(seed=0)
    original = env.reset

    def reset(**kwargs):
        return original(**{**kwargs, "options": {"start": (x, 0.0, 0.3), "goal": BED_GOAL}})

    env.reset = reset
    controller = Controller(StillPolicy(), PARTITION, "rl")
    record = ioda.run_episode(ioda.PartitionedControl(env, controller), user, steps, seed=0)
    setup = PourSetup(env=env, policy=StillPolicy(), history=None, partition=PARTITION,
                      max_steps=steps, settle_s=0.5)
    trial = ioda.Trial(user=user)
    return {**record.summary(), **Pour().results(setup, trial, record)}, env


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


# -- users ---------------------------------------------------------------------------------


@pytest.mark.parametrize("tip", [1.0, -1.0])
def test_reactive_user_pours_into_the_bin_it_is_over_and_rolls_back(tip):
    user = ReactiveUser(tip=tip, lag_steps=2)
    result, env = pour_in_place(user, x=0.0, steps=130)
    assert result["bin_3_g"] >= 40  # the middle bin, the one under the cup
    assert result["bin_3_g"] == max(result[f"bin_{i}_g"] for i in range(1, 6))
    assert 2 in user.poured_bins
    # Having poured, it rolled back below where beads flowed.
    assert tip * result["roll_deg"][-1] < user.flow_deg - 5


def test_expectation_user_pours_at_its_planned_time_and_returns_to_level():
    user = ExpectationUser([1.5], pour_deg=92.0, pour_s=0.5)
    result, _ = pour_in_place(user, steps=70)
    roll = result["roll_deg"]
    assert roll[:5].max() < 25  # still near level at the start
    assert roll[25:40].max() > 80  # at the pour angle around t = 1.5 s
    assert abs(roll[-1]) < 10  # back to level afterwards
    assert result["bin_3_g"] >= 20


def test_users_delay_and_noise_change_the_command():
    obs = np.zeros(8)
    info = {"cup_pos": np.array([-0.4, 0.0, 0.3]), "bin_mass_g": np.zeros(5),
            "scale_g": np.zeros(5), "spilling": False, "beads_in_cup": 200}
    late = ReactiveUser(lag_steps=3)
    assert late.act(obs, info)[0] > 0  # over the first bin: rolls toward the pour
    far = {**info, "cup_pos": np.array([0.3, 0.0, 0.3])}
    assert late.act(obs, far)[0] > 0  # it has not yet seen the cup move on
    for _ in range(3):
        late.act(obs, far)
    assert late.pouring is False and late.poured_bins == [0]  # now it has: bin done
    noisy = [ExpectationUser([2.0], noise=0.3, rng=np.random.default_rng(i)).act(obs, info)[0]
             for i in range(5)]
    assert np.std(noisy) > 0.05
    with pytest.raises(ValueError, match="lag_steps"):
        ReactiveUser(lag_steps=-1)
    with pytest.raises(ValueError, match="reading"):
        ReactiveUser(reading="eyes")


def info_at(x, in_cup=200, bins=None):
    """What a user sees with the cup at ``x`` (no physics)."""
    return {"cup_pos": np.array([x, 0.0, 0.3]), "bin_mass_g": np.zeros(5) if bins is None else bins,
            "scale_g": np.zeros(5), "spilling": False, "beads_in_cup": in_cup}


def drive(user, xs, roll0=0.0):
    """Feed ``user`` a cup at each x of ``xs``; the roll integrates its commands (deg per step)."""
    from ioda.tasks.pour.users import STEP_DEG

    user.reset()
    roll, rolls = roll0, []
    for x in xs:
        obs = np.zeros(8)
        obs[3] = np.radians(roll)
        roll += STEP_DEG * float(user.act(obs, info_at(x))[0])
        rolls.append(roll)
    return np.array(rolls)


@pytest.mark.parametrize("cap", [45.0, 70.0])
def test_the_level_caps_the_roll_the_user_drives(cap):
    user = ReactiveUser(max_roll_deg=cap, lag_steps=4)
    result, _ = pour_in_place(user, x=0.0, steps=60)
    assert np.abs(result["roll_deg"]).max() <= cap + 5.0  # the wrist servo lags a few degrees
    assert result["beads_in_cup"] == 60  # beads leave only past about 80 deg
    uncapped = drive(ReactiveUser(lag_steps=4), [0.0] * 60)
    assert uncapped.max() > cap + 5  # the same user without the cap rolls further


def test_a_lagged_user_knows_its_own_commands_and_does_not_overshoot():
    user = ExpectationUser([1.0], pour_deg=60.0, pour_s=1.0, lag_steps=4)
    rolls = drive(user, [-0.5] * 40)
    assert 58.0 <= rolls.max() <= 62.0


def test_the_waiting_user_holds_its_next_pour_until_the_cup_gets_there():
    carry_t, carry_x = np.array([0.0, 4.0]), np.array([-0.5, 0.5])  # 0.25 m/s in the watched carry
    kwargs = {"crossing_times": [1.0, 3.0], "pour_deg": 60.0, "pour_s": 0.4, "carry_t": carry_t,
              "carry_x": carry_x}
    stuck = [-0.5 + 0.25 * min(k * 0.05, 1.0) for k in range(100)]  # the robot stops at 1 s
    waiting = drive(ExpectationUser(wait_for_robot=True, **kwargs), stuck)
    timed = drive(ExpectationUser(**kwargs), stuck)
    assert waiting[10:30].max() > 55 and timed[10:30].max() > 55  # both pour the first flower
    assert timed[50:70].max() > 55  # the timed user pours again at 3 s, over the same spot
    assert waiting[40:].max() < 5  # the waiting one levels the cup and waits
    moving = [-0.5 + 0.25 * k * 0.05 for k in range(100)]
    assert drive(ExpectationUser(wait_for_robot=True, **kwargs), moving)[50:70].max() > 55


def test_the_late_reactive_user_waits_for_the_end_then_pours_any_bin():
    user = ReactiveUser(order="any", start_x=0.35, lag_steps=0)
    assert np.all(drive(user, [0.0] * 10) < 1.0)  # over bin 3, but not yet at the end
    rolls = drive(user, [0.4] * 20)
    assert rolls.max() > 60 and user.current == 4  # over the last bin: pours
    user.act(np.zeros(8), info_at(0.2))  # the robot moved back over bin 4
    assert user.poured_bins == [4]
    user.act(np.zeros(8), info_at(0.2))
    assert user.current == 3  # and it pours there, though the cup passed it before
    with pytest.raises(ValueError, match="order='sideways' is unknown"):
        ReactiveUser(order="sideways")


# -- oracles and measures ------------------------------------------------------------------


def test_the_tilt_oracle_and_flag_rates():
    from ioda.tasks.pour.oracle import flag_rates, max_roll, tilted_beyond

    history = ioda.History.load(CARRY_HISTORY)
    limit = max_roll(history)
    assert 0 < limit < np.radians(10)
    states = np.repeat(history.states[:1], 4, axis=0)
    states[:, 3] = [0.0, limit / 2, 2 * limit, -np.radians(90)]
    np.testing.assert_array_equal(tilted_beyond(states, limit), [False, False, True, True])
    assert flag_rates([True, True, False, False], [True, False, True, False]) == (0.5, 0.5)
    tpr, fpr = flag_rates([True, False], [True, True])
    assert tpr == 0.5 and np.isnan(fpr)


@pytest.mark.parametrize("seed", POLICY_SEEDS)
def test_the_behaviour_oracle_is_quiet_on_d_and_fires_on_a_pouring_cup(seed):
    from ioda.core.policy_files import load_sac_actor
    from ioda.tasks.pour import policy_path
    from ioda.tasks.pour.oracle import BehaviourOracle

    policy = load_sac_actor(policy_path(seed))
    history = ioda.History.load(history_path(seed))
    oracle = BehaviourOracle(history, policy)
    assert not oracle(history.states).any()
    tilted = history.states[history.episode_ids == 0].copy()
    tilted[:, 3], tilted[:, 7] = np.radians(90), 0.5
    assert oracle(tilted).mean() > 0.5
    with pytest.raises(ValueError, match="task.oracle_tol=0"):
        BehaviourOracle(history, policy, tol=0)


def test_measures_of_the_papers_patterns():
    from ioda.tasks.pour import measures

    assert measures.flowers_watered([68, 40, 10, 0, 200]) == 3
    assert measures.top_two_share([68] * 5) == pytest.approx(0.4)
    assert measures.top_two_share([0, 150, 0, 10, 0]) == 1.0
    assert np.isnan(measures.top_two_share([0] * 5))
    path = np.stack([np.linspace(-0.5, 0.5, 21), np.zeros(21), np.full(21, 0.3)], axis=1)
    toward_user = path + [0.0, -0.1, 0.0]
    away = path + [0.0, 0.1, 0.0]
    assert measures.away_from_user(toward_user) == 0.0
    assert measures.away_from_user(away) == pytest.approx(0.1)
    assert measures.phase_deviation(path, path) == pytest.approx(0.0)
    stopped = np.vstack([path[:5], np.repeat(path[5:6], 10, axis=0), path[5:]])  # waits on the path
    assert measures.path_deviation(stopped, path) == pytest.approx(0.0, abs=1e-9)
    assert measures.phase_deviation(stopped, path) > 0.1
    assert measures.path_deviation(away, path) == pytest.approx(0.1)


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
    register_plugin_configs()
    with initialize_config_module("ioda.conf", version_base="1.3"):
        cfg = compose("config", overrides=[f"+experiment={experiment}"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert cfg.task.name == "pour" and str(cfg.hydra.mode) == "RunMode.MULTIRUN"
    assert "task.policy_seed" in params
    if experiment in ("paper_pour", "pour_strategies"):
        assert cfg.detector.name == "deep_svdd" and cfg.metric.name == "l1" and cfg.metric.axes is None
        assert params["condition"] == "rl,stop,ioda" and params["task.policy_seed"] == "0,1,2"
        assert cfg.episodes >= 20


@pytest.mark.parametrize("kind", ["detector", "metric", "search"])
def test_every_registered_plugin_runs_a_pour_trial(cfg_of, tmp_path, kind):
    for name in ioda.registry(kind):
        overrides = ["condition=ioda", "task.n_beads=0", "task.max_steps=25", "task.settle_s=0.05",
                     "task.history_rollouts=30", "episodes=1", "progress=false", "detector=knn",
                     f"{kind}={name}"]
        if name == "deep_svdd":
            overrides.append("detector.epochs=2")
        if name == "learned":
            overrides.append("metric.epochs=2")
        summary = run(cfg_of(*overrides), tmp_path / f"{kind}_{name}")
        assert summary["errors"] == 0 and 0 <= summary["ood_fraction"] <= 1, (kind, name)
        if kind != "detector" or name in ("knn", "deep_svdd"):
            # By 25 steps the user has rolled the cup far past anything in D. (iforest and
            # HBOS score one feature far out of range like the most extreme training value,
            # so they may never flag the pour; they must run, not detect.)
            assert summary["ood_fraction"] > 0, (kind, name)


def test_distance_detectors_flag_a_tilted_cup():
    history = ioda.History.load(CARRY_HISTORY)
    tilted = np.repeat(history.states[20:21], 3, axis=0)
    tilted[:, 3] = np.radians([45.0, 90.0, 120.0])
    for name in ("knn", "deep_svdd"):
        detector = ioda.create("detector", name).fit(history.states)
        assert detector.predict(tilted).all(), name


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
                            "expectation_wait, reactive, reactive_late"),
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

