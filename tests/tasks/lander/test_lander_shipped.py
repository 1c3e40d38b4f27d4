"""The shipped lander policies and histories, the registered task's presets, and ``ioda-play``.

These need the trained actors and their histories under ``ioda/tasks/lander/`` (see
docs/lander.md for the commands) and the task registered among the built-in plugins;
until both are there the module is skipped, saying which is missing.
"""

import json
import os

import numpy as np
import pandas as pd
import pytest

import ioda
from ioda.core.training import rollout
from ioda.tasks.lander import POLICY_SEEDS, history_path, policy_path
from ioda.tasks.lander.history import ROLLOUTS
from ioda.tasks.lander.policy import load_actor
from ioda.tasks.lander.train import PilotedLander, on_pad

MISSING = [f"{p.parent.name}/{p.name}" for s in POLICY_SEEDS
           for p in (policy_path(s), history_path(s)) if not p.is_file()]
REGISTERED = "lander" in ioda.registry("task")
pytestmark = pytest.mark.skipif(
    bool(MISSING) or not REGISTERED,
    reason=f"lander not shipped yet: missing {MISSING[:4]}{'...' if len(MISSING) > 4 else ''}; "
           f"registered: {REGISTERED}")


@pytest.mark.parametrize("seed", POLICY_SEEDS)
def test_each_shipped_policy_has_its_summary_and_its_own_history(seed):
    summary = json.loads(policy_path(seed).with_suffix(".json").read_text())
    assert summary["seed"] == seed and summary["best_success"] > 0
    history = ioda.History.load(history_path(seed))
    assert history.n_episodes == ROLLOUTS and history.dim == 8 and history.actions.shape[1] == 2


def test_a_shipped_policy_lands_on_the_pad_with_the_training_pilot():
    actor, env = load_actor(policy_path(0)), PilotedLander()
    landed = [on_pad(rollout(actor, env, 50_000 + i, clip=True)) for i in range(5)]
    assert sum(landed) >= 3


@pytest.mark.parametrize("experiment", ["paper_lander", "leaderboard_lander", "leaderboard_lander_ci"])
def test_the_lander_presets_compose_as_sweeps(experiment):
    from ioda.bench.compose import compose

    cfg = compose("config", [f"+experiment={experiment}"], return_hydra_config=True)
    assert str(cfg.hydra.mode) == "RunMode.MULTIRUN" and cfg.task.name == "lander"
    assert "task.level" in cfg.hydra.sweeper.params


def test_a_keyboard_episode_plays_through_the_window_and_is_recorded(tmp_path, monkeypatch):
    monkeypatch.setitem(os.environ, "SDL_VIDEODRIVER", "dummy")
    monkeypatch.setitem(os.environ, "SDL_AUDIODRIVER", "dummy")
    from ioda.bench.compose import compose
    from ioda.core.results import job_problem
    from ioda.play.app import play
    from ioda.play.devices import key_log_for

    commands = np.tile([1.0, 1.0, 0.0, -1.0], 30)  # right, right, none, left: the side engines
    (tmp_path / "keys.json").write_text(json.dumps(key_log_for(commands)))
    cfg = compose("play", [f"cache_dir={tmp_path / 'cache'}", "task=lander", "detector=knn",
                           "task.max_steps=120", "device=scripted", "participant=tester",
                           "window.realtime=false", "window.video=false",
                           f"device.log={tmp_path / 'keys.json'}"])
    summary = play(cfg, tmp_path / "job")
    assert summary["trials"] == 1 and job_problem(tmp_path / "job") is None
    row = pd.read_csv(tmp_path / "job" / "results.csv").iloc[0]
    assert row["user"] == "human:tester" and row["task"] == "lander"
