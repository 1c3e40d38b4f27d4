"""ioda-bench grow=true: each episode the user drives joins D before the next episode."""

import json

import numpy as np
import pandas as pd
import pytest

from ioda.bench.compose import compose
from ioda.bench.growing import episode_history, growing_rows
from ioda.bench.run import Run
from ioda.core.errors import IODAError
from ioda.core.history import History

FAST = ["task=nav2d", "task.level=sparse", "detector=knn", "metric=l1", "search=kdtree",
        "task.max_steps=60", "episodes=3", "progress=false"]


def cfg(tmp_path, *more):
    return compose("config", [f"cache_dir={tmp_path / 'cache'}", *FAST, *more])


@pytest.fixture(scope="module")
def grown(tmp_path_factory):
    """A growing ioda job and its rows and step, with the plain (fixed D) job beside it."""
    tmp = tmp_path_factory.mktemp("grow")
    run = Run(cfg(tmp, "grow=true"))
    summary = run.execute(tmp / "job")
    rows, step = growing_rows(Run(cfg(tmp, "grow=true")))
    Run(cfg(tmp)).execute(tmp / "fixed")
    return tmp, summary, rows, step, run.setup.history


def test_each_episode_runs_on_d_grown_by_the_ones_before(grown):
    tmp, _, _, step, history = grown
    job = pd.read_csv(tmp / "job" / "results.csv")
    sizes, steps = job["history_size"].to_numpy(), job["steps"].to_numpy()
    assert sizes[0] == len(history)
    np.testing.assert_array_equal(np.diff(sizes), steps[:-1])  # +|episode i| before episode i+1
    # the last episode is not added (nothing runs after it)
    assert len(step.history) == sizes[-1] and step.history.n_episodes == history.n_episodes + 2
    np.testing.assert_array_equal(step.history.states[:len(history)], history.states)


def test_the_first_episode_is_the_plain_jobs_and_later_ones_differ(grown):
    tmp, _, _, _, _ = grown
    job, fixed = (pd.read_csv(tmp / name / "results.csv") for name in ("job", "fixed"))
    assert "history_size" not in fixed
    assert job.loc[0, "score"] == fixed.loc[0, "score"] and job.loc[0, "steps"] == fixed.loc[0, "steps"]
    with np.load(tmp / "job" / "trajectories.npz") as a, np.load(tmp / "fixed" / "trajectories.npz") as b:
        np.testing.assert_array_equal(a["detector_score_0"], b["detector_score_0"])
        # D grew by the user's own first episode: the states of the second score otherwise
        first = min(len(a["detector_score_1"]), len(b["detector_score_1"]))
        assert not np.allclose(a["detector_score_1"][:first], b["detector_score_1"][:first])


def test_a_growing_job_is_reproducible_and_names_grow_in_its_config(grown):
    tmp, summary, rows, _, _ = grown
    job = pd.read_csv(tmp / "job" / "results.csv")
    np.testing.assert_array_equal(job["score"], [r["score"] for r in rows])
    np.testing.assert_array_equal(job["history_size"], [r["history_size"] for r in rows])
    config = json.loads((tmp / "job" / "summary.json").read_text())["config"]
    assert config["grow"] is True and summary["trials"] == 3


def test_the_grown_step_equals_one_built_on_the_grown_d(grown, tmp_path):
    """knn shares the exact search: episode 2 of the growing job is episode 2 under a step
    fitted from scratch on D + the job's own episodes 0 and 1."""
    tmp, _, _, step, history = grown
    run = Run(cfg(tmp))
    grown_d = History(step.history.states, step.history.episode_ids, step.history.next_states,
                      step.history.actions)
    fresh = run.step(grown_d)
    env = run.env(run.setup.controller("ioda", ioda=fresh))
    trial = run.trial(2)
    record = run.episode(trial, env)
    job = pd.read_csv(tmp / "job" / "results.csv")
    assert record.steps == job.loc[2, "steps"]
    assert run.row(trial, record, episode=2, step=fresh)["score"] == pytest.approx(job.loc[2, "score"])


def test_under_rl_grow_changes_nothing_but_adds_the_column(tmp_path):
    plain = Run(cfg(tmp_path, "condition=rl")).execute(tmp_path / "plain")
    grown_summary = Run(cfg(tmp_path, "condition=rl", "grow=true")).execute(tmp_path / "grown")
    a, b = (pd.read_csv(tmp_path / name / "results.csv") for name in ("plain", "grown"))
    assert (b["history_size"] == 425).all()  # sparse: the 10 watched rollouts
    pd.testing.assert_frame_equal(a, b.drop(columns="history_size"))
    assert plain["trials"] == grown_summary["trials"] == 3


def test_episode_history_matches_the_fields_of_the_d_it_extends(grown):
    _, _, _, step, _ = grown
    run = Run(cfg(grown[0], "condition=rl", "episodes=1"))
    record = run.episode(run.trial(0), run.env(run.controller()))
    full = episode_history(record)
    assert len(full) == record.steps and full.actions.shape == (record.steps, 2)
    np.testing.assert_array_equal(full.next_states[:-1], full.states[1:])
    bare = episode_history(record, like=History(np.zeros((3, 4))))
    assert bare.next_states is None and bare.actions is None
    empty = type(record)(**{**vars(record), "ood": np.zeros(0, bool)})
    with pytest.raises(IODAError, match="recorded no step"):
        episode_history(empty)
