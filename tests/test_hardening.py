"""Careless input at the boundaries: no NaN reaches an env, nothing is silently coerced, D is frozen."""

import numpy as np
import pytest

import ioda
from ioda.core.synthetic import far_states, trajectories


@pytest.fixture(scope="module")
def step():
    return ioda.build(trajectories(800, 2, seed=0), detector="knn", metric="l1", search="kdtree")


# -- actions ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("user", "robot", "who"),
    [
        (None, [0.0, 0.0], "user_action .the user's command. is None"),
        ([np.nan], [0.0, 0.0], "user_action .the user's command. is not finite"),
        ([0.5], [0.0, np.inf], "robot_action .the policy's output. is not finite"),
        (["a"], [0.0, 0.0], "user_action .the user's command. must be numeric"),
    ],
)
def test_compose_refuses_missing_and_non_finite_actions_naming_who(user, robot, who):
    with pytest.raises(ioda.IODAError, match=who):
        ioda.Partition([0], 2).compose(user, robot)


def test_a_nan_policy_action_never_reaches_the_env():
    ctrl = ioda.Controller(lambda obs: np.array([np.nan, np.nan]), ioda.Partition([0], 2), "rl")
    with pytest.raises(ioda.IODAError, match="policy's output"):
        ctrl.act(np.zeros(2), [0.1])


def test_out_of_bounds_actions_are_clipped_and_counted_or_refused():
    import gymnasium as gym

    class Line(gym.Env):
        observation_space = gym.spaces.Box(-9.0, 9.0, shape=(2,))
        action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,))

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(2, dtype=np.float32), {}

        def step(self, action):
            return np.asarray(action, dtype=np.float32), 0.0, False, False, {}

    ctrl = ioda.Controller(lambda obs: np.array([0.0, 3.0]), ioda.Partition([0], 2), "rl")
    clipping = ioda.PartitionedControl(Line(), ctrl)
    clipping.reset(seed=0)
    obs, *_ = clipping.step([0.5])
    np.testing.assert_allclose(obs, [0.5, 1.0])
    assert clipping.clipped_steps == 1
    strict = ioda.PartitionedControl(Line(), ctrl, clip=False)
    strict.reset(seed=0)
    with pytest.raises(ioda.IODAError, match="outside the env's action bounds"):
        strict.step([0.5])


# -- coercions -------------------------------------------------------------------------


@pytest.mark.parametrize("axes", [[0.9], ["01"], "01", [True], [np.float64(1.0)]])
def test_partition_axes_must_be_integers(axes):
    with pytest.raises(ioda.IODAError, match="user_axes must"):
        ioda.Partition(user_axes=axes, action_dim=3)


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


def test_episode_ids_beyond_int64_and_a_negative_episode_count_are_refused():
    with pytest.raises(ioda.IODAError, match="fit in int64"):
        ioda.History(np.zeros((2, 2)), np.array([0, 2**63], dtype=np.uint64))
    history = ioda.History(np.zeros((4, 2)), np.array([0, 0, 1, 2]))
    for n in (-1, 0, True, 1.5):
        with pytest.raises(ioda.IODAError, match="positive number of episodes"):
            history.first_episodes(n)
    assert history.first_episodes(2).n_episodes == 2


# -- a frozen history -------------------------------------------------------------------


def test_changing_the_callers_array_after_build_changes_nothing():
    states = trajectories(500, 2, seed=3).states.copy()
    history = ioda.History(states)
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree")
    states[:] = 1000.0  # the caller's array, after build
    imagined, ood, info = step.imagine(np.array([5.0, 5.0]))
    assert ood[0] and np.abs(imagined[0]).max() < 100
    np.testing.assert_array_equal(imagined[0], history.states[info["index"][0]])
    with pytest.raises(ValueError, match="read-only"):
        history.states[0, 0] = 1.0


# -- results: resume and the report trust only whole jobs --------------------------------


@pytest.fixture
def finished_job(tmp_path):
    from hydra import compose, initialize_config_module

    from ioda.bench.app import run
    from ioda.bench.configs import register_plugin_configs

    register_plugin_configs()

    def cfg(*extra):
        with initialize_config_module("ioda.conf", version_base="1.3"):
            return compose("config", overrides=["condition=rl", "episodes=3", "progress=false",
                                                "task.max_steps=30", "task.history_rollouts=20",
                                                f"cache_dir={tmp_path / 'cache'}", *extra])

    out = tmp_path / "sweep" / "0"
    run(cfg(), out)
    return cfg, out, run


def _mtime(path):
    return path.stat().st_mtime_ns


@pytest.mark.parametrize("damage", ["cut_rows", "random_bytes", "corrupt_summary", "drop_arrays"])
def test_resume_reruns_a_job_whose_files_are_not_whole(finished_job, damage, caplog):
    cfg, out, run = finished_job
    results = out / "results.csv"
    if damage == "cut_rows":
        results.write_text("\n".join(results.read_text().splitlines()[:-1]) + "\n")
    elif damage == "random_bytes":
        results.write_bytes(np.random.default_rng(0).bytes(300))
    elif damage == "corrupt_summary":
        (out / "summary.json").write_text('{"summary": {"tri')
    else:
        (out / "trajectories.npz").unlink()
    with caplog.at_level("WARNING", logger="ioda.bench"):
        summary = run(cfg("resume=true"), out)
    assert "not complete" in caplog.text and summary["trials"] == 3
    import pandas as pd

    assert len(pd.read_csv(results)) == 3


def test_resume_skips_a_whole_job(finished_job):
    cfg, out, run = finished_job
    before = _mtime(out / "results.csv")
    run(cfg("resume=true"), out)
    assert _mtime(out / "results.csv") == before


def test_the_report_lists_an_unreadable_job_and_reports_the_rest(finished_job, capsys):
    from ioda.report.cli import main as report_main

    cfg, out, run = finished_job
    broken = out.parent / "1"
    run(cfg("seed=1"), broken)
    (broken / "results.csv").write_bytes(b"\x00\xff garbage")
    assert report_main([str(out.parent)]) == 0
    assert "skipped 1:" in capsys.readouterr().err
    report = (out.parent / "report" / "report.md").read_text()
    assert "Unreadable jobs" in report and "- 1: results.csv is not the file" in report
    import pandas as pd

    assert set(pd.read_csv(out.parent / "report" / "results.csv")["job"].astype(str)) == {"0"}


# -- files -------------------------------------------------------------------------------


def test_a_bit_flipped_npz_and_a_directory_target_give_clear_errors(tmp_path):
    history = ioda.History(np.random.default_rng(0).normal(size=(200, 3)))
    path = history.save(tmp_path / "h.npz")
    data = bytearray(path.read_bytes())
    for i in range(100, len(data), 97):
        data[i] ^= 0xFF
    (tmp_path / "bad.npz").write_bytes(bytes(data))
    with pytest.raises(ioda.IODAError, match="bad.npz is not a readable history file"):
        ioda.History.load(tmp_path / "bad.npz")
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(ioda.IODAError, match="it is a directory"):
        history.save(tmp_path / "dir.npz")
