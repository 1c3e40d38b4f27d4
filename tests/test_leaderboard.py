"""The leaderboard: the ranking keeps every setting, P(improvement), the JSON, the page rendered
from it, and the command that writes into the folder it is given."""

import json

import numpy as np
import pandas as pd
import pytest

from ioda.core.errors import IODAError
from ioda.report.cli import main as report_main
from ioda.report.leaderboard import page, rank, read_document, render
from ioda.report.leaderboard.cli import main as leaderboard_main
from ioda.report.leaderboard.document import to_document
from ioda.report.leaderboard.markdown import explain

SETTINGS = ("far", "mid", "near", "sparse")


def runs_table(scores: dict[str, dict[str, list[float]]], **columns) -> pd.DataFrame:
    """One row per run: ``scores[detector][level]`` holds the runs (one per policy seed)."""
    rows = []
    for detector, levels in scores.items():
        for level, values in levels.items():
            for seed, value in enumerate(values):
                rows.append({"job": f"{detector}_{level}_{seed}", "task": "nav2d",
                             "condition": "ioda", "detector": detector, "variant": "return",
                             "level": level, "policy_seed": seed, "score": value,
                             "ioda_ms_per_step": 0.1, **columns})
    return pd.DataFrame(rows)


def test_a_detector_worse_in_exactly_one_setting_and_equal_elsewhere_ranks_below():
    """`worse` runs exactly as `best` does on every policy of three settings and is lower on
    every policy of `sparse`, a quarter of all runs."""
    same = {lv: [0.2, 0.9, 0.95, 0.95] for lv in SETTINGS[:3]}
    best = same | {"sparse": [0.3] * 4}
    worse = same | {"sparse": [0.2] * 4}
    ranking = rank(runs_table({"worse": worse, "best": best}), "nav2d", "score", reps=200)
    first, second = ranking.entries
    assert (first.detector, second.detector) == ("best", "worse")
    # only `sparse` tells them apart: the other three are left out of the score
    assert ranking.left_out == ["return, far", "return, mid", "return, near"]
    assert first.score == (1.0, 1.0, 1.0) and second.score == (0.0, 0.0, 0.0)


def test_the_score_is_the_mean_over_settings_of_the_runs_rescaled_on_each_policy():
    """Hand-worked. far, policy 0: a 0.0, b 0.75, c 0.5, so a=0, b=1, c=2/3; policy 1: a 0.5,
    b 0.75, c 0.5, so a=0, b=1, c=0. sparse has the same runs on both policies: a 0.75,
    b 0.5, c 0.625, so a=1, b=0, c=0.5."""
    table = runs_table({"a": {"far": [0.0, 0.5], "sparse": [0.75, 0.75]},
                        "b": {"far": [0.75, 0.75], "sparse": [0.5, 0.5]},
                        "c": {"far": [0.5, 0.5], "sparse": [0.625, 0.625]}})
    ranking = rank(table, "nav2d", "score", reps=100)
    scores = {e.detector: e.score[0] for e in ranking.entries}
    assert scores == pytest.approx({"a": 0.5, "b": 0.5, "c": (1 / 3 + 0.5) / 2})
    assert ranking.entries[0].units["return, far"] in ({0: 0.0, 1: 0.0}, {0: 1.0, 1: 1.0})
    assert ranking.ranges == {"return, far": (0.25, 0.75), "return, sparse": (0.5, 0.75)}
    # a and b tie: the better raw mean goes first (b 0.625, a 0.5), then c
    assert [e.detector for e in ranking.entries] == ["b", "a", "c"]
    assert [e.mean[0] for e in ranking.entries] == [0.625, 0.5, 0.5625]


def test_rescaling_on_each_policy_cancels_what_a_policy_does_to_every_detector():
    """Policies that differ by far more than the detectors do: each detector's raw runs
    spread widely, but `good` is 0.05 above `fair` on every policy, and both lie between
    `never` and `oracle`, so on each policy `good` rescales to 0.75 and `fair` to 0.5."""
    base = np.array([0.1, 0.5, 0.3, 0.8, 0.6])
    table = runs_table({"never": {"far": list(base)}, "fair": {"far": list(base + 0.1)},
                        "good": {"far": list(base + 0.15)}, "oracle": {"far": list(base + 0.2)}})
    ranking = rank(table, "nav2d", "score", reps=200)
    score = {e.detector: e.score for e in ranking.entries}
    assert score["good"] == pytest.approx((0.75, 0.75, 0.75))
    assert score["fair"] == pytest.approx((0.5, 0.5, 0.5))
    assert score["fair"][2] < score["good"][1]  # separated, although the raw runs overlap
    raw = {e.detector: e.mean for e in ranking.entries}
    assert raw["good"][0] - raw["good"][1] < raw["fair"][0] + raw["fair"][1]


def test_a_lower_is_better_metric_makes_the_lowest_error_the_best():
    rows = runs_table({"good": {"far": [100.0, 110.0], "sparse": [200.0, 210.0]},
                       "bad": {"far": [300.0, 320.0], "sparse": [330.0, 340.0]}})
    rows = rows.assign(task="pour", pour_error=rows["score"]).drop(columns=["score", "variant"])
    ranking = rank(rows, "pour", "pour_error", reps=100)
    good, bad = ranking.entries
    assert (good.detector, good.score[0], bad.score[0]) == ("good", 1.0, 0.0)
    assert ranking.ranges["far"] == (310.0, 105.0)  # (worst, best) in grams


@pytest.fixture
def leaderboard_frame():
    rng = np.random.default_rng(0)
    rows = []
    for detector, level in (("good", 0.9), ("middling", 0.55), ("bad", 0.1)):
        for setting in ("far", "sparse"):
            for seed in range(4):
                job = f"{detector}_{setting}_{seed}"
                for episode in range(3):
                    score = float(np.clip(level + rng.normal(0, 0.03), 0, 1))
                    rows.append({"job": job, "task": "nav2d", "variant": "leave_penalty",
                                 "level": setting, "user": "x_position", "condition": "ioda",
                                 "detector": detector, "metric": "l1", "search": "kdtree",
                                 "seed": 0, "policy_seed": seed, "episode": episode,
                                 "score": score, "success": score > 0.5, "steps": 100,
                                 "ioda_ms_per_step": 0.2, "expectation_deviation": 1 - score,
                                 "flagged_fraction": level, "auroc_outside": level,
                                 "tpr_outside": level, "fpr_outside": 0.05})
    return pd.DataFrame(rows)


def document_of(frame, tmp_path, *args):
    out = tmp_path / "board"
    frame.to_csv(tmp_path / "results.csv", index=False)
    assert leaderboard_main([str(tmp_path / "results.csv"), "--out", str(out), "--reps", "200",
                             *args]) == 0
    return out, read_document(out / "leaderboard.json")


def test_the_json_holds_ranks_cis_detection_settings_and_improvements(leaderboard_frame, tmp_path):
    out, document = document_of(leaderboard_frame, tmp_path)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [
        "img", "img/nav2d_improvement.png", "img/nav2d_profile.png", "leaderboard.json",
        "leaderboard.md"]
    good, middling, bad = document["entries"]
    assert [good["rank"], good["detector"], good["runs"]] == [1, "good", 8]
    assert good["score"]["low"] > middling["score"]["high"]
    assert good["detection"]["auroc_outside"]["mean"] == pytest.approx(0.9)
    assert set(good["by_setting"]) == {"leave_penalty, far", "leave_penalty, sparse"}
    assert good["intervention_cost"] is None and document["labels"] == ["outside"]
    assert {"better": "good", "worse": "bad"} in document["separations"]
    pair = next(p for p in document["improvement"] if (p["x"], p["y"]) == ("good", "bad"))
    assert (pair["point"], pair["low"], pair["high"], pair["settings"]) == (1.0, 1.0, 1.0, 2)
    assert len(document["improvement"]) == 3  # every pair once, the better-ranked first


def test_the_page_is_rendered_from_the_json_alone(leaderboard_frame, tmp_path):
    out, document = document_of(leaderboard_frame, tmp_path, "--title", "Board")
    text = (out / "leaderboard.md").read_text()
    assert text == page(document, "Board")
    assert "| 1 | `good` | 8 |" in text and "`good` > `middling`, `bad`" in text
    assert "![probability of improvement](img/nav2d_improvement.png)" in text
    assert "detector=glob(*)" in text and "`detector=a,b`" in text
    again = tmp_path / "again"
    assert leaderboard_main([str(out / "leaderboard.json"), "--out", str(again),
                             "--title", "Board"]) == 0
    assert (again / "leaderboard.md").read_text() == text


def test_the_improvement_table_bolds_pairs_whose_ci_excludes_a_half(leaderboard_frame, tmp_path):
    _, document = document_of(leaderboard_frame, tmp_path)
    table = render(document).split("| P(row better than column) |")[1].splitlines()
    assert table[2] == "| `good` |  | **1.00** | **1.00** |"
    assert table[4] == "| `bad` | **0.00** | **0.00** |  |"


def test_an_intervention_cost_column_is_shown_when_the_runs_carry_it(leaderboard_frame, tmp_path):
    frame = leaderboard_frame.assign(intervention_cost=lambda f: 1 - f["flagged_fraction"])
    _, document = document_of(frame, tmp_path)
    good = document["entries"][0]
    assert good["intervention_cost"]["mean"] == pytest.approx(0.1)
    assert "intervention_cost" in document["columns"]
    text = render(document)
    assert "| intervention cost |" in text.splitlines()[4]
    assert "10% of its steps are projected where the unaltered policy was right" in text


def test_a_lower_is_better_page_says_so_and_ranks_the_lowest_first(leaderboard_frame, tmp_path):
    frame = leaderboard_frame.assign(task="pour", pour_error=lambda f: 340 * (1 - f["score"]),
                                     tip=1.0).drop(columns=["score", "variant"])
    out, document = document_of(frame, tmp_path)
    assert document["lower_is_better"] is True
    assert [e["detector"] for e in document["entries"]] == ["good", "middling", "bad"]
    means = [e["mean"]["mean"] for e in document["entries"]]
    assert means == sorted(means)
    assert "(lower is better: the lowest is 1)" in (out / "leaderboard.md").read_text()
    assert "against" in explain(document["entries"][2], document)


def test_a_leaderboard_of_one_seed_per_setting_claims_no_separation(leaderboard_frame, tmp_path):
    _, document = document_of(leaderboard_frame[leaderboard_frame["policy_seed"] == 0], tmp_path)
    assert document["separations"] is None
    assert "Non-overlapping score CIs: not computed" in render(document)


def test_a_pour_leaderboard_strata_are_level_and_user_and_it_tabulates_columns_per_setting(
        leaderboard_frame, tmp_path):
    """Two users make two settings per level; no success column where the task has none;
    the share flagged and an asked-for column get a per-setting table each."""
    frame = leaderboard_frame.assign(task="pour", pour_error=lambda f: 340 * (1 - f["score"]),
                                     phase_deviation_m=lambda f: 1 - f["score"])
    frame = frame.drop(columns=["score", "variant", "success"])
    frame.loc[frame["episode"] == 2, "user"] = "reactive"
    frame["job"] = frame["job"] + "_" + frame["user"]
    _, document = document_of(frame, tmp_path, "--columns", "phase_deviation_m")
    assert document["setting_keys"] == ["level", "user"]
    assert set(document["entries"][0]["by_setting"]) == {
        "far, reactive", "far, x_position", "sparse, reactive", "sparse, x_position"}
    text = render(document)
    assert "| success |" not in text and "Mean `phase_deviation_m` per setting" in text
    flagged = text.split("Mean `flagged_fraction` per setting")[1]
    assert "| `good` | 0.90 ± 0.00 |" in flagged


def test_a_detector_level_with_the_top_one_everywhere_is_not_said_to_trail_it(
        leaderboard_frame, tmp_path):
    twin = leaderboard_frame[leaderboard_frame["detector"] == "good"].assign(
        detector="twin", job=lambda f: "twin_" + f["job"])
    _, document = document_of(pd.concat([leaderboard_frame, twin]), tmp_path)
    assert "is not behind" in explain(document["entries"][1], document)
    assert "largest gap" in explain(document["entries"][-1], document)
    assert "misses most unfamiliar states" in explain(document["entries"][-1], document)


def test_the_leaderboard_joins_several_sweeps_without_mixing_their_jobs(leaderboard_frame, tmp_path):
    """Job numbers restart in each sweep: two CSVs make twice the runs, not merged ones."""
    first = leaderboard_frame[leaderboard_frame["level"] == "far"]
    second = leaderboard_frame[leaderboard_frame["level"] == "sparse"]
    paths = [tmp_path / "a.csv", tmp_path / "b.csv"]
    for frame, path in zip((first, second), paths, strict=True):
        frame.assign(job=lambda f: f["job"].astype("category").cat.codes).to_csv(path, index=False)
    out = tmp_path / "site"
    assert leaderboard_main([*map(str, paths), "--out", str(out), "--name", "two",
                             "--img", str(out / "pictures"), "--title", "Leaderboard: two sweeps",
                             "--runs", str(tmp_path / "runs.csv"), "--reps", "100"]) == 0
    text = (out / "two.md").read_text()
    assert text.startswith("# Leaderboard: two sweeps") and "| 1 | `good` | 8 |" in text
    assert "![performance profiles](pictures/nav2d_profile.png)" in text
    assert len(pd.read_csv(tmp_path / "runs.csv")) == 24
    assert json.loads((out / "two.json").read_text())["format"] == "ioda-leaderboard/1"


def test_the_command_needs_an_output_folder_and_one_task(leaderboard_frame, tmp_path, capsys):
    leaderboard_frame.to_csv(tmp_path / "results.csv", index=False)
    with pytest.raises(SystemExit):
        leaderboard_main([str(tmp_path / "results.csv")])
    assert "--out" in capsys.readouterr().err
    two = pd.concat([leaderboard_frame, leaderboard_frame.assign(task="pour")])
    two.to_csv(tmp_path / "two.csv", index=False)
    with pytest.raises(ValueError, match=r"tasks \['nav2d', 'pour'\]; name one with --task"):
        leaderboard_main([str(tmp_path / "two.csv"), "--out", str(tmp_path / "x")])


def test_the_report_of_a_detector_sweep_holds_the_leaderboard_and_its_json(
        leaderboard_frame, tmp_path):
    csv_path = tmp_path / "results.csv"
    leaderboard_frame.to_csv(csv_path, index=False)
    assert report_main([str(csv_path)]) == 0
    text = (tmp_path / "report.md").read_text()
    assert "### Leaderboard: detectors under IODA" in text
    assert "across policy seeds" in text and "| seeds |" in text
    assert read_document(tmp_path / "nav2d_leaderboard.json")["entries"][0]["detector"] == "good"


# -- the page's pieces, exactly --------------------------------------------------------------


def entry_doc(rank_, name, score, by_setting, detection=None, **fields):
    """A leaderboard document's entry, as the JSON holds it."""
    ci = {"mean": score, "half": 0.05}
    return {"rank": rank_, "detector": name, "runs": 4, "settings_counted": 2,
            "score": {"point": score, "low": score - 0.1, "high": score + 0.1},
            "iqm": {"point": score, "low": score - 0.1, "high": score + 0.1}, "mean": ci,
            "success": fields.get("success", ci), "detection": detection or {},
            "intervention_cost": None, "ms_per_step": fields.get("cost", 0.1),
            "by_setting": by_setting, "per_setting": {}}


@pytest.fixture
def two_entries():
    """`knn` with detection numbers and a setting without a CI; `never` with neither."""
    knn = entry_doc(1, "knn", 0.8, {"far": {"mean": 0.9, "half": 0.01},
                                    "near": {"mean": 0.7, "half": None}},
                    {"auroc_outside": {"mean": 0.95, "half": 0.01},
                     "tpr_outside": {"mean": 0.9, "half": 0.0},
                     "fpr_outside": {"mean": 0.05, "half": 0.0},
                     "flagged_fraction": {"mean": 0.125, "half": 0.0}},
                    success={"mean": 0.75, "half": 0.1}, cost=0.1234)
    never = entry_doc(2, "never", 0.6, {"far": {"mean": 0.5, "half": 0.02}},
                      success={"mean": 0.5, "half": 0.2}, cost=0.0)
    return {"metric": "score", "lower_is_better": False, "labels": ["outside"],
            "settings": ["far", "near"], "setting_keys": ["level"], "left_out": [],
            "columns": [], "entries": [knn, never], "separations": [],
            "improvement": [{"x": "knn", "y": "never", "point": 0.7, "low": 0.55,
                             "high": 0.85}]}


def test_the_ranking_table_and_the_detection_table_of_two_entries(two_entries):
    from ioda.report.leaderboard.markdown import detection_table, ranking_table

    assert ranking_table(two_entries).splitlines() == [
        "| rank | detector | runs | score [95% CI] | score mean | success | flagged | ms / step |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        "| 1 | `knn` | 4 | 0.80 [0.70, 0.90] | 0.80 ± 0.05 | 0.75 ± 0.10 | 0.12 | 0.123 |",
        "| 2 | `never` | 4 | 0.60 [0.50, 0.70] | 0.60 ± 0.05 | 0.50 ± 0.20 | n/a | 0.000 |"]
    assert detection_table(two_entries).splitlines() == [
        "| detector | AUROC outside | TPR / FPR outside | score IQM [95% CI] |",
        "| --- | --- | --- | --- |",
        "| `knn` | 0.95 ± 0.01 | 0.90 / 0.05 | 0.80 [0.70, 0.90] |",
        "| `never` | n/a | n/a / n/a | 0.60 [0.50, 0.70] |"]


def test_the_setting_table_and_the_improvement_table(two_entries):
    from ioda.report.leaderboard.markdown import improvement_table, setting_table

    assert setting_table(two_entries).splitlines() == [
        "| detector | far | near |", "| --- | --- | --- |",
        "| `knn` | 0.90 ± 0.01 | 0.70 |", "| `never` | 0.50 ± 0.02 | n/a |"]
    assert improvement_table(two_entries).splitlines()[2:] == [
        "| `knn` |  | **0.70** |", "| `never` | **0.30** |  |"]


def test_touching_score_cis_do_not_separate_two_entries():
    from ioda.report.leaderboard.document import separations
    from ioda.report.leaderboard.entries import Entry, Ranking

    def made(name, score):
        return Entry(detector=name, runs=4, score=score, iqm=score, mean=(0.5, 0.1),
                     success=(0.5, 0.1), detection={}, cost=0.1)

    ranking = Ranking([made("a", (0.8, 0.7, 0.9)), made("b", (0.6, 0.5, 0.7))], [], [], {}, [],
                      "policy_seed", 10, 0)
    assert separations(ranking) == []
    ranking.entries[1].score = (0.6, 0.5, 0.69)
    assert separations(ranking) == [{"better": "a", "worse": "b"}]


def test_the_explanations_of_two_entries(two_entries):
    knn, never = two_entries["entries"]
    assert explain(knn, two_entries) == (
        "**1. `knn`** (score 0.80) flags 12% of steps; 90% of the steps with `outside` (TPR) "
        "and 5% of the others (FPR), AUROC 0.95: it catches the unfamiliar states and leaves "
        "the familiar ones alone. Its lowest setting: near (0.70).")
    assert explain(never, two_entries).startswith("**2. `never`** (score 0.60) flags n/a% of "
                                                  "steps: it catches")


def test_the_largest_gap_to_the_top_entry_compares_means_not_half_widths(two_entries):
    """The top entry's half-width is 0 in `near` and 0.9 in `far`: by the means the gap is
    in `near` (0.4 against 0.1), by the half-width in `far`."""
    top = entry_doc(1, "good", 0.85, {"near": {"mean": 0.9, "half": 0.0},
                                      "far": {"mean": 0.8, "half": 0.9}})
    worse = entry_doc(2, "worse", 0.6, {"near": {"mean": 0.5, "half": 0.01},
                                        "far": {"mean": 0.7, "half": 0.01}})
    document = {**two_entries, "entries": [top, worse]}
    assert "largest gap to `good`: near (0.50 ± 0.01 against 0.90 ± 0.00)" in explain(worse, document)


def test_failed_jobs_and_other_conditions_make_no_entry():
    table = runs_table({"a": {"far": [0.5, 0.6]}, "b": {"far": [0.4, 0.5]}}, error="")
    crashed = runs_table({"crashed": {"far": [9.0, 9.0]}}, error="ValueError: boom")
    rl = runs_table({"rl_run": {"far": [9.0, 9.0]}}).assign(condition="rl")
    ranking = rank(pd.concat([table, crashed, rl]), "nav2d", "score", reps=50)
    assert [e.detector for e in ranking.entries] == ["a", "b"]


def test_a_detector_missing_a_setting_is_named_on_the_page():

    table = runs_table({"a": {"far": [0.5, 0.6], "near": [0.9, 0.8]},
                        "b": {"far": [0.4, 0.5], "near": [0.7, 0.7]}, "c": {"far": [0.1, 0.2]}})
    document = to_document(rank(table, "nav2d", "score", reps=50), "nav2d", "score")
    assert [e["settings_counted"] for e in document["entries"]] == [2, 2, 1]
    assert "Not every detector ran in every setting: `c` 1 of 2;" in render(document)


def test_the_json_holds_each_pairs_paired_difference_and_the_page_names_the_unseparated():
    """`good` beats `fair` by 0.02 on every policy, where policies differ by far more: the
    paired CI separates them although their own CIs overlap; `twin` runs as `good` does."""
    base = [0.1, 0.5, 0.3, 0.8, 0.6]
    table = runs_table({"never": {"far": [b - 0.3 for b in base]},
                        "fair": {"far": [b + 0.18 for b in base]},
                        "good": {"far": [b + 0.2 for b in base]},
                        "twin": {"far": [b + 0.2 for b in base]}})
    document = to_document(rank(table, "nav2d", "score", reps=200), "nav2d", "score")
    pairs = {(p["better"], p["worse"]): p for p in document["paired"]}
    good_fair = pairs.get(("good", "fair")) or pairs[("twin", "fair")]
    assert good_fair["separated"] and good_fair["low"] > 0
    twins = pairs.get(("good", "twin")) or pairs[("twin", "good")]
    assert not twins["separated"] and twins["point"] == 0
    assert document["rescaled_per_run"] is True
    text = render(document)
    assert "every pair not listed here is separated" in text
    assert ("`good` - `twin`" in text) != ("`twin` - `good`" in text)


def test_the_command_ranks_only_the_detectors_named(leaderboard_frame, tmp_path):
    out, document = document_of(leaderboard_frame, tmp_path, "--detectors", "good", "bad")
    assert [e["detector"] for e in document["entries"]] == ["good", "bad"]
    with pytest.raises(IODAError, match=r"--detectors names \['nope'\], which the results do not"):
        leaderboard_main([str(tmp_path / "results.csv"), "--out", str(out), "--detectors", "nope"])


def test_a_wide_board_splits_its_setting_tables_and_lists_p_improvement_down_the_ranks():
    from ioda.report.leaderboard.markdown import WIDEST

    levels = [f"l{i}" for i in range(WIDEST + 2)]
    names = [f"d{i}" for i in range(WIDEST + 1)]
    table = runs_table({n: {lv: [0.9 - 0.1 * i + 0.01 * s for s in range(3)] for lv in levels}
                        for i, n in enumerate(names)})
    text = render(to_document(rank(table, "nav2d", "score", reps=50), "nav2d", "score"))
    heads = [line for line in text.splitlines() if line.startswith("| detector | return, l")]
    assert [h.count("|") - 2 for h in heads] == [WIDEST, 2]
    assert "| `d0` | `d1` | 1.00 [1.00, 1.00] |" in text
    assert "P(row better than column)" not in text
