"""Study mode: two scripted participants through a two-condition protocol, then ioda-report on the folder."""

import json

import numpy as np
import pandas as pd
import pytest

from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.results import job_problem
from ioda.play.study import run_participant
from ioda.report.cli import main as report_main

ANSWERS = {"rl": {"expectation": 2, "surprise": 6}, "ioda": {"expectation": 6, "surprise": 2}}


def script(quit_at: str | None = None) -> list[dict]:
    """Return on every message, Return to end practice, right held in episodes, the answers above."""
    log = [{"screen": "message/*", "frame": 1, "down": "return"},
           {"screen": "message/*", "frame": 2, "up": "return"},
           {"screen": "practice", "frame": 5, "down": "return"},
           {"screen": "episode/*", "frame": 0, "down": "right"},
           {"screen": "episode/*", "frame": 10, "up": "right"},
           {"screen": "questions/*", "frame": 0, "down": "return"}]  # no answer yet: ignored
    for condition, answers in ANSWERS.items():
        for question, answer in answers.items():
            screen = f"questions/{condition}/{question}"
            log += [{"screen": screen, "frame": 1, "down": str(answer)},
                    {"screen": screen, "frame": 2, "down": "return"}]
    if quit_at:
        log.append({"screen": quit_at, "frame": 1, "down": "escape"})
    return log


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Participants 0 and 1 of the demo_nav2d protocol; participant 1 quits once and resumes."""
    from ioda.bench.compose import compose

    tmp = tmp_path_factory.mktemp("study")
    logs = {"plain": script(), "quits": script(quit_at="questions/ioda/surprise")}
    for name, log in logs.items():
        (tmp / f"{name}.json").write_text(json.dumps(log))

    def cfg(participant, log, *more):
        return compose("play", [
            "+study=demo_nav2d", f"participant={participant}", f"study.dir={tmp / 'study'}",
            f"cache_dir={tmp / 'cache'}", "window.realtime=false", "detector=knn",
            "task.history_rollouts=40", "task.max_steps=30", "study.practice.seconds=1",
            "device=scripted", f"device.log={tmp / log}.json", *more])

    run_participant(cfg(0, "plain"))
    run_participant(cfg(1, "quits"))  # quits at its first condition's second question
    stopped = json.loads((tmp / "study" / "participant_1" / "participant.json").read_text())
    run_participant(cfg(1, "plain"))  # resumes
    return tmp / "study", cfg, stopped


def test_participants_get_the_counterbalanced_orders(study):
    root, _, _ = study
    orders = {p: json.loads((root / f"participant_{p}" / "participant.json").read_text())["order"]
              for p in (0, 1)}
    assert orders == {0: ["rl", "ioda"], 1: ["ioda", "rl"]}
    for p, order in orders.items():
        for position, condition in enumerate(order, 1):
            job = root / f"participant_{p}" / f"{position}_{condition}"
            assert job_problem(job) is None
            row = pd.read_csv(job / "results.csv").iloc[0]
            assert (row["condition"], row["position"], row["participant"]) == (condition, position, p)
            assert row["user"] == f"human:{p}" and row["order"] == ">".join(order)


def test_the_answers_are_saved_with_their_condition(study):
    root, _, _ = study
    for p in (0, 1):
        state = json.loads((root / f"participant_{p}" / "participant.json").read_text())
        assert state["answers"] == ANSWERS
        assert state["done"] == ["practice", "familiarization", *state["order"]] and "finished" in state
        for job in (root / f"participant_{p}").glob("*_*"):
            condition = job.name.split("_", 1)[1]
            row = pd.read_csv(job / "results.csv").iloc[0]
            assert {q: row[f"q_{q}"] for q in ANSWERS[condition]} == ANSWERS[condition]
            saved = json.loads((job / "answers.json").read_text())
            assert saved["answers"] == ANSWERS[condition] and saved["scale"] == 7


def test_a_participant_who_quits_resumes_at_the_unfinished_condition(study):
    _, _, stopped = study
    assert stopped["done"] == ["practice", "familiarization"] and stopped["answers"] == {}


def test_familiarization_shows_the_rollout_of_d_and_practice_ends_on_return(study):
    root, cfg, _ = study
    from ioda.play.session import Session

    seen = History.load(root / "participant_0" / "seen.npz")
    session = Session(cfg(0, "plain"))
    try:
        history = session.setup.history
        watched = history.states[history.episode_ids == 0]
        assert len(seen) == min(len(watched), 30)  # the env truncates at task.max_steps=30
        np.testing.assert_allclose(seen.states, watched[:len(seen)], atol=1e-5)
    finally:
        session.close()
    practice = json.loads((root / "participant_0" / "practice.json").read_text())
    assert practice["seconds"] == pytest.approx(5 / 20)  # Return at frame 5 of 20 steps per second


def test_a_participant_of_another_protocol_cannot_join_the_folder(study):
    _, cfg, _ = study
    with pytest.raises(IODAError, match="another protocol"):
        run_participant(cfg(2, "plain", "study.conditions=[rl,stop]"))
    with pytest.raises(IODAError, match="participant .* must be an integer >= 0, got 'alice'"):
        run_participant(cfg("alice", "plain"))


def test_ioda_report_on_the_study_folder_draws_the_likert_and_performance_figures(study, capsys):
    root, _, _ = study
    assert report_main([str(root)]) == 0
    report = root / "report"
    for picture in ("likert.png", "performance.png", "correlation.png"):
        assert (report / picture).stat().st_size > 0
    text = (report / "report.md").read_text()
    assert "Fig. 3" in text and "Fig. 4" in text and "Fig. 6" in text
    assert "| 0 | rl>ioda | rl, ioda |" in text and "| 1 | ioda>rl | ioda, rl |" in text
    # the expectation answers: rl 2 and 2, ioda 6 and 6
    assert "| rl | 2 | 2 ± 0 | 0 |" in text and "| ioda | 2 | 6 ± 0 | 0 |" in text
    collected = pd.read_csv(report / "results.csv")
    assert len(collected) == 4 and set(collected["user"]) == {"human:0", "human:1"}
