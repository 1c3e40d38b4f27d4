"""The leaderboard across tasks: each task rescaled on its own, tasks weighing the same, where
they agree and disagree, the command that writes the page and its JSON."""

import json

import pandas as pd
import pytest

from ioda.core.errors import IODAError
from ioda.report.leaderboard.across import main, rank_across, render_across


def runs(task: str, scores: dict[str, list[float]], level: str = "far", seeds: int = 4):
    """One row per run of ``task``: ``scores[detector]`` is added to a per-seed base."""
    rows = []
    for detector, offsets in scores.items():
        for seed in range(seeds):
            value = 0.1 * seed + offsets[seed % len(offsets)]
            row = {"job": f"{task}/{detector}/{level}/{seed}", "task": task, "condition": "ioda",
                   "detector": detector, "level": level, "policy_seed": seed,
                   "ioda_ms_per_step": 0.1}
            if task == "pour":
                row.update(pour_error=100.0 * (1 - value), user="expectation")
            else:
                row.update(score=value, variant="return")
            rows.append(row)
    return pd.DataFrame(rows)


def test_the_score_across_tasks_is_the_mean_of_each_tasks_own_score():
    # nav2d: a 1, b 0.5, c 0 on every policy; pour (lower error is better): a 1, b 0, c 0.5
    frame = pd.concat([runs("nav2d", {"a": [0.4], "b": [0.2], "c": [0.0]}),
                       runs("pour", {"a": [0.4], "b": [0.0], "c": [0.2]})])
    across = rank_across(frame, reps=200)
    score = {e.detector: e.score for e in across.entries}
    assert score["a"] == pytest.approx((1.0, 1.0, 1.0))
    assert score["b"][0] == pytest.approx(0.25) and score["c"][0] == pytest.approx(0.25)
    assert across.entries[0].detector == "a"
    assert {e.detector: e.tasks["pour"][0] for e in across.entries} == pytest.approx(
        {"a": 1.0, "b": 0.0, "c": 0.5})
    assert ("a", "b") in across.agree and ("a", "c") in across.agree
    assert across.disagree == [("b", "c", "nav2d", "pour")]
    assert across.kendall[("nav2d", "pour")] == pytest.approx(1 / 3)
    text = render_across(across)
    assert "`b` > `c` on nav2d, `c` > `b` on pour" in text and "nav2d vs pour 0.33" in text


def test_a_detector_run_on_one_task_only_ranks_below_and_is_named():
    frame = pd.concat([runs("nav2d", {"a": [0.4], "b": [0.0], "solo": [0.5]}),
                       runs("pour", {"a": [0.4], "b": [0.0]})])
    across = rank_across(frame, reps=100)
    assert [e.detector for e in across.entries][-1] == "solo"
    assert "`solo` (pour)" in render_across(across)


def test_one_task_or_unshared_policies_are_refused():
    with pytest.raises(IODAError, match=r"two or more registered tasks; the results hold \['nav2d'\]"):
        rank_across(runs("nav2d", {"a": [0.4], "b": [0.0]}))
    lone = runs("pour", {"a": [0.4], "b": [0.0]}).drop(columns="policy_seed")
    with pytest.raises(IODAError, match="task 'pour' has fewer than two detectors run on shared"):
        rank_across(pd.concat([runs("nav2d", {"a": [0.4], "b": [0.0]}), lone]))


def test_the_command_writes_the_page_its_json_and_its_picture(tmp_path):
    runs("nav2d", {"a": [0.4], "b": [0.0]}).to_csv(tmp_path / "nav2d.csv", index=False)
    runs("pour", {"a": [0.4], "b": [0.0]}).to_csv(tmp_path / "pour.csv", index=False)
    out = tmp_path / "board"
    assert main([str(tmp_path / "nav2d.csv"), str(tmp_path / "pour.csv"), "--out", str(out),
                 "--reps", "100"]) == 0
    document = json.loads((out / "leaderboard_tasks.json").read_text())
    assert [e["detector"] for e in document["entries"]] == ["a", "b"]
    assert document["tasks"] == ["nav2d", "pour"]
    assert (out / "img" / "leaderboard_tasks_profile.png").stat().st_size > 0
    assert "![performance profiles across tasks](img/leaderboard_tasks_profile.png)" in (
        out / "leaderboard_tasks.md").read_text()
