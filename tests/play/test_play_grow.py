"""ioda-play with a growing D: each driven episode extends the step for the next trial, live."""

import json

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.results import job_problem
from ioda.play.app import play
from ioda.play.study import PROTOCOL_LIMITS, Protocol, read_state, run_participant

FAST = ["task=nav2d", "task.level=sparse", "detector=knn", "search=kdtree", "task.max_steps=40",
        "device=scripted", "participant=tester"]
RIGHT = [{"screen": "episode/*", "frame": 0, "down": "right"},
         {"screen": "episode/*", "frame": 15, "up": "right"}]


def test_free_play_grows_d_by_each_episode(compose_play, key_log, tmp_path):
    cfg = compose_play(*FAST, "episodes=3", "grow=true", f"device.log={key_log(RIGHT)}")
    summary = play(cfg, tmp_path / "job")
    assert summary["trials"] == 3 and job_problem(tmp_path / "job") is None
    rows = pd.read_csv(tmp_path / "job" / "results.csv")
    sizes, steps = rows["history_size"].to_numpy(), rows["steps"].to_numpy()
    assert sizes[0] == 425  # sparse: the 10 watched rollouts
    np.testing.assert_array_equal(np.diff(sizes), steps[:-1])
    assert np.isfinite(rows["grow_wait_ms"]).all() and (rows["grow_wait_ms"] >= 0).all()
    config = json.loads((tmp_path / "job" / "summary.json").read_text())["config"]
    assert config["grow"] is True


def test_free_play_equals_ioda_bench_grow_on_the_same_commands(compose_play, key_log, tmp_path):
    """The person's episodes under a growing D are what ioda-bench grow=true gives a user
    who sends the same commands: the same D, the same projections."""
    from ioda.bench.compose import compose
    from ioda.bench.growing import grow
    from ioda.bench.run import Run
    from ioda.core.episode import User

    cfg = compose_play(*FAST, "episodes=2", "grow=true", f"device.log={key_log(RIGHT)}")
    play(cfg, tmp_path / "job")
    with np.load(tmp_path / "job" / "trajectories.npz") as arrays:
        person = [arrays[f"trajectory_{i}"] for i in range(2)]

    class Keys(User):  # right held for frames 0-14: x at full rate, then nothing
        def reset(self):
            self.t = 0

        def act(self, obs, info):
            self.t += 1
            return np.array([1.0 if self.t <= 15 else 0.0])

    run = Run(compose("config", [f"cache_dir={tmp_path / 'cache'}", *FAST[:5], "progress=false"]))
    step = run.step(History(run.setup.history.states, run.setup.history.episode_ids,
                            run.setup.history.next_states, run.setup.history.actions))
    env = run.env(run.setup.controller("ioda", ioda=step))
    for i in range(2):
        trial = run.trial(i)
        record = trial.run(env, run.setup.max_steps, run.setup.expectation, user=Keys())
        np.testing.assert_allclose(person[i], record.observations[:, :2])
        grow(step, record, background=False)


def protocol(**study):
    base = {"name": "t", "task": "nav2d", "conditions": ["rl", "ioda"],
            "familiarization": {"episodes": [0]},
            "questions": {"scale": 7, "items": [{"id": "a", "text": "?"}]}}
    return OmegaConf.create({**base, **study})


def test_a_protocol_beyond_its_bounds_is_refused_before_it_is_read():
    assert Protocol.from_cfg(protocol(grow=True)).grow
    deep: dict = {}
    node = deep
    for _ in range(PROTOCOL_LIMITS["depth"] + 2):
        node["x"] = {}
        node = node["x"]
    with pytest.raises(IODAError, match=r"nests deeper than 8 levels \(at study\.text\.x\.x"):
        Protocol.from_cfg(protocol(text=deep))
    with pytest.raises(IODAError, match="holds 51 entries; a protocol may hold at most 50"):
        Protocol.from_cfg(protocol(questions={"items": [{"id": f"q{i}", "text": "?"} for i in range(51)]}))
    with pytest.raises(IODAError, match="more than 2000 config nodes"):
        Protocol.from_cfg(protocol(familiarization={"episodes": list(range(2500))}))
    with pytest.raises(IODAError, match="study.text.task holds 6000 characters; .* at most 5000"):
        Protocol.from_cfg(protocol(text={"task": "x" * 6000}))
    with pytest.raises(IODAError, match="study.grow='yes' must be true or false"):
        Protocol.from_cfg(protocol(grow="yes"))
    with pytest.raises(IODAError, match=r"grows the D of the ioda condition, but .*\['rl', 'stop'\]"):
        Protocol.from_cfg(protocol(grow=True, conditions=["rl", "stop"]))


def test_study_files_read_back_are_bounded(tmp_path):
    big = tmp_path / "study.json"
    big.write_text(json.dumps({"pad": "x" * (2**20 + 10)}))
    with pytest.raises(IODAError, match="over 1048576 bytes"):
        read_state(big)
    deep = tmp_path / "participant.json"
    deep.write_text("[" * 200_000 + "]" * 200_000)
    with pytest.raises(IODAError, match="nested too deep"):
        read_state(deep)
    huge = tmp_path / "huge.json"
    huge.write_text('{"trials": 1e400}')
    with pytest.raises(IODAError, match="out of range"):
        read_state(huge)


ANSWERS = [{"screen": "message/*", "frame": 1, "down": "return"},
           {"screen": "message/*", "frame": 2, "up": "return"},
           {"screen": "episode/*", "frame": 0, "down": "right"},
           {"screen": "episode/*", "frame": 15, "up": "right"},
           {"screen": "questions/*", "frame": 1, "down": "4"},
           {"screen": "questions/*", "frame": 2, "down": "return"}]


@pytest.fixture(scope="module")
def grown_study(tmp_path_factory):
    """Participant 0 (rl, then ioda) of demo_nav2d with study.grow=true; participant 2 quits
    at its ioda trial's questions and resumes."""
    from ioda.bench.compose import compose

    tmp = tmp_path_factory.mktemp("grown_study")
    (tmp / "plain.json").write_text(json.dumps(ANSWERS))
    quits = [*ANSWERS, {"screen": "questions/ioda/surprise", "frame": 1, "down": "escape"}]
    (tmp / "quits.json").write_text(json.dumps(quits))

    def cfg(participant, log):
        return compose("play", [
            "+study=demo_nav2d", f"participant={participant}", f"study.dir={tmp / 'study'}",
            f"cache_dir={tmp / 'cache'}", "window.realtime=false", "detector=knn",
            "task.level=sparse", "task.max_steps=40", "study.practice.seconds=0", "+study.grow=true",
            "device=scripted", f"device.log={tmp / log}.json"])

    run_participant(cfg(0, "plain"))
    run_participant(cfg(2, "quits"))
    stopped = json.loads((tmp / "study" / "participant_2" / "participant.json").read_text())
    run_participant(cfg(2, "plain"))
    return tmp / "study", stopped


def test_a_study_grows_the_participants_d_across_trials(grown_study):
    root, _ = grown_study
    folder = root / "participant_0"
    first, second = (pd.read_csv(folder / name / "results.csv").iloc[0] for name in ("1_rl", "2_ioda"))
    assert first["history_size"] == 425  # the ioda step's D when the rl trial ran
    assert second["history_size"] == 425 + first["steps"]  # grown by the rl trial the person drove
    driven = History.load(folder / "driven.npz")
    assert driven.n_episodes == 2 and len(driven) == first["steps"] + second["steps"]
    assert json.loads((root / "study.json").read_text())["protocol"]["grow"] is True


def test_a_resumed_participant_gets_the_d_grown_by_the_trials_done_before(grown_study):
    root, stopped = grown_study
    assert stopped["done"] == ["familiarization", "rl"]  # quit during the ioda trial's questions
    folder = root / "participant_2"
    first, second = (pd.read_csv(folder / name / "results.csv").iloc[0] for name in ("1_rl", "2_ioda"))
    assert second["history_size"] == 425 + first["steps"]  # driven.npz, not the quit attempt
    assert History.load(folder / "driven.npz").n_episodes == 2
