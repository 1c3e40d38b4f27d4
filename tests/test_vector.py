"""Vector envs: PartitionedControl over a gymnasium vector env, and jobs that run N episodes at a time."""

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import ioda
from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.episode import run_episode
from ioda.core.errors import IODAError
from ioda.core.task import Trial
from ioda.core.vector import SubEnv, VectorPartitionedControl, policy_rows, run_episodes, vector_env

TIMING = ("ioda_ms_per_step", "trial_cpu_s", "trial_wall_s")


class Track(gym.Env):
    """A point pushed along a line; the reset's ``limit`` option ends the episode after that many
    steps, and it counts every step it takes (so a parked sub-env that is stepped shows)."""

    observation_space = gym.spaces.Box(-100.0, 100.0, (2,), dtype=np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float64)

    def __init__(self):
        self.calls = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.limit = (options or {}).get("limit", 1000)
        self.s, self.t = self.np_random.uniform(-1, 1, size=2), 0
        return self.s.copy(), {"t": 0}

    def step(self, action):
        self.calls += 1
        self.t += 1
        self.s = self.s + 0.5 * np.asarray(action)
        return self.s.copy(), float(self.s[0]), self.t >= self.limit, False, {"t": self.t}


class Pusher(ioda.User):
    """Pushes axis 0 by a noisy amount from its own generator; succeeds past ``goal``."""

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)
        self.seen = 0

    def reset(self):
        self.seen = 0

    def act(self, obs, info):
        return np.array([0.8 + 0.1 * self.rng.normal()])

    def observe(self, obs, info):
        self.seen += 1


def track_trials(n):
    """Trials that end at different steps: by the env (``limit``), by success, or by the budget."""
    limits, goals = [3, 20, 20, 5, 20, 9], [99.0, 1.5, 99.0, 99.0, 2.5, 99.0]
    return [Trial(user=Pusher(e), reset_seed=100 + e, reset_options={"limit": limits[e]},
                  succeeded=lambda obs, info, goal=goals[e]: obs[0] > goal) for e in range(n)]


def same_episode(a, b):
    for field in ("observations", "user_actions", "actions", "rewards", "ood", "detector_score",
                  "stopped", "index", "distance", "deviation"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert (a.end, a.error, a.steps) == (b.end, b.error, b.steps)
    assert [{k: v for k, v in i.items() if k != "ioda"} for i in a.infos] == \
        [{k: v for k, v in i.items() if k != "ioda"} for i in b.infos]


@pytest.mark.parametrize("condition", ["rl", "ioda"])
def test_sub_envs_that_end_at_different_times_record_what_the_serial_loop_does(condition):
    D = ioda.History(np.random.default_rng(0).normal(size=(300, 2)))
    step = ioda.build(D, "knn", "l1", "brute") if condition == "ioda" else None
    controller = ioda.Controller(lambda obs: np.array([0.0, 0.3]) - 0.1 * obs, ioda.Partition([0], 2),
                                 condition, ioda=step)
    serial = [run_episode(ioda.PartitionedControl(Track(), controller), t.user, 12,
                          seed=t.reset_seed, options=t.reset_options, succeeded=t.succeeded)
              for t in track_trials(5)]
    envs = [Track(), Track()]
    venv = VectorPartitionedControl(vector_env(envs), controller)
    trials = track_trials(5)
    ended = []
    records = run_episodes(venv, lambda e, sub: trials[e], 5, 12,
                           on_end=lambda e, trial, record, sub: ended.append(e))
    assert {r.end for r in records} == {"terminated", "success", "max_steps"}
    assert sorted(ended) == list(range(5)) and ended != list(range(5))  # out of order
    for a, b in zip(serial, records, strict=True):
        same_episode(a, b)
    # A parked sub-env is never stepped: the envs took exactly the recorded steps.
    assert sum(env.calls for env in envs) == sum(r.steps for r in records)
    if condition == "ioda":
        assert any(r.ood.any() for r in records)


def test_more_sub_envs_than_episodes_park_the_spare_ones_untouched():
    controller = ioda.Controller(lambda obs: np.array([0.0, 0.3]), ioda.Partition([0], 2), "rl")
    envs = [Track(), Track(), Track()]
    trials = track_trials(2)
    records = run_episodes(VectorPartitionedControl(vector_env(envs), controller),
                           lambda e, sub: trials[e], 2, 12)
    assert (records[0].end, records[0].steps) == ("terminated", 3) and records[1].steps > 0
    assert envs[2].calls == 0 and sum(env.calls for env in envs) == sum(r.steps for r in records)
    assert run_episodes(VectorPartitionedControl(vector_env([Track()]), controller),
                        lambda e, sub: trials[e], 0, 12) == []


def test_the_sac_actor_gives_each_row_of_a_batch_bit_for_bit_as_alone():
    run = Run(compose("config", ["task=nav2d", "cache_dir=null", "progress=false"]))
    policy = run.setup.policy
    states = np.random.default_rng(1).normal(size=(9, 4)).astype(np.float32)
    alone = np.stack([policy(s) for s in states])
    np.testing.assert_array_equal(policy_rows(policy, states), alone)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_a_sub_env_passes_gymnasiums_env_checker():
    check_env(SubEnv(Track(), 0), skip_render_check=True)


def test_a_vector_env_with_autoreset_or_plain_sub_envs_is_refused():
    controller = ioda.Controller(lambda obs: np.zeros(2), ioda.Partition([0], 2), "rl")
    plain = SyncVectorEnv([Track, Track], autoreset_mode=AutoresetMode.DISABLED)
    with pytest.raises(IODAError, match="SubEnv"):
        VectorPartitionedControl(plain, controller)
    autoreset = SyncVectorEnv([lambda i=i: SubEnv(Track(), i) for i in range(2)])
    with pytest.raises(IODAError, match="DISABLED"):
        VectorPartitionedControl(autoreset, controller)
    env = Track()
    with pytest.raises(IODAError, match="distinct"):
        vector_env([env, env])


def test_a_stateful_detector_is_refused_over_several_sub_envs_and_runs_over_one():
    D = ioda.History(np.random.default_rng(0).normal(size=(300, 2)),
                     np.repeat(np.arange(6), 50))
    step = ioda.build(D, "window", "l1", "kdtree", detector_params={"inner": "knn", "w": 3})
    controller = ioda.Controller(lambda obs: np.array([0.0, 0.3]), ioda.Partition([0], 2), "ioda",
                                 ioda=step)
    with pytest.raises(IODAError, match="'window' is stateful"):
        VectorPartitionedControl(vector_env([Track(), Track()]), controller)
    trials = track_trials(3)
    serial = [run_episode(ioda.PartitionedControl(Track(), controller), t.user, 10,
                          seed=t.reset_seed, options=t.reset_options, succeeded=t.succeeded)
              for t in trials]
    trials = track_trials(3)
    venv = VectorPartitionedControl(vector_env([Track()]), controller)
    for a, b in zip(serial, run_episodes(venv, lambda e, sub: trials[e], 3, 10), strict=True):
        same_episode(a, b)


def test_a_per_episode_failure_predicate_must_be_each_sub_envs_own():
    class Held(ioda.EpisodePredicate):
        def __call__(self, obs):
            return False

    controller = ioda.Controller(lambda obs: np.zeros(2), ioda.Partition([0], 2), "stop",
                                 failure=Held())
    with pytest.raises(IODAError, match="Held keeps per-episode state"):
        VectorPartitionedControl(vector_env([Track(), Track()]), controller)
    VectorPartitionedControl(vector_env([Track(), Track()]), controller, failures=[Held(), Held()])


@pytest.mark.parametrize("value", [0, -2])
def test_bad_vector_envs_values_are_refused(value):
    with pytest.raises(IODAError, match=f"vector_envs={value} must be a positive integer"):
        Run(compose("config", ["task=nav2d", f"vector_envs={value}", "cache_dir=null"]))


@pytest.mark.parametrize("value", ["two", "2.5"])
def test_vector_envs_that_are_not_integers_do_not_compose(value):
    with pytest.raises(Exception, match="vector_envs"):
        compose("config", ["task=nav2d", f"vector_envs={value}"])


def test_a_stateful_detector_fails_a_vector_job_naming_it(tmp_path):
    run = Run(compose("config", ["task=nav2d", "detector=window", "detector.inner=knn",
                                 "vector_envs=2", "episodes=2", "task.history_rollouts=20",
                                 "cache_dir=null", "progress=false"]))
    with pytest.raises(IODAError, match="'window' is stateful.*vector_envs=1"):
        run.execute(tmp_path)


def job(tmp_path, name, overrides):
    out = tmp_path / name
    Run(compose("config", [*overrides, "cache_dir=null", "progress=false"])).execute(out)
    frame = pd.read_csv(out / "results.csv")
    with np.load(out / "trajectories.npz", allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    return frame.drop(columns=[c for c in TIMING if c in frame]), arrays


def assert_same_job(serial, vector):
    (a, arrays_a), (b, arrays_b) = serial, vector
    pd.testing.assert_frame_equal(a, b)
    assert arrays_a.keys() == arrays_b.keys()
    for key in arrays_a:
        np.testing.assert_array_equal(arrays_a[key], arrays_b[key], err_msg=key)


NAV2D = ["task=nav2d", "episodes=5", "task.max_steps=60", "task.history_rollouts=40",
         "detector=knn"]


@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_a_nav2d_job_in_a_vector_env_writes_the_serial_jobs_rows(tmp_path, condition):
    overrides = [*NAV2D, f"condition={condition}"]
    serial = job(tmp_path, "serial", overrides)
    vector = job(tmp_path, "vector", [*overrides, "vector_envs=3"])
    assert_same_job(serial, vector)
    if condition == "ioda":
        assert serial[0]["ood_fraction"].gt(0).any()  # IODA projected: the batch did something


@pytest.mark.slow
@pytest.mark.parametrize("condition", ["stop", "ioda"])
def test_a_pour_job_in_a_vector_env_writes_the_serial_jobs_rows(tmp_path, condition):
    # stop: each sub-env's SpillWatch reads its own copy of the MuJoCo env; results()
    # settles the beads in the env that ran the episode.
    overrides = ["task=pour", "episodes=3", "task.max_steps=70", "task.n_beads=40",
                 "detector=knn", f"condition={condition}"]
    serial = job(tmp_path, "serial", overrides)
    vector = job(tmp_path, "vector", [*overrides, "vector_envs=2"])
    assert_same_job(serial, vector)
    acted = "stopped_fraction" if condition == "stop" else "ood_fraction"
    assert serial[0][acted].gt(0).any()  # STOP held the robot / IODA projected: not a no-op


def test_a_pour_policy_that_reads_its_env_is_refused(tmp_path):
    run = Run(compose("config", ["task=pour", "task.carry=watched", "condition=rl", "episodes=2",
                                 "vector_envs=2", "task.n_beads=0", "cache_dir=null",
                                 "progress=false"]))
    with pytest.raises(IODAError, match="WatchedCarry reads the env's state"):
        run.execute(tmp_path)
