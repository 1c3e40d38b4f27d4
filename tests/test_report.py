"""The report's statistics equal hand-computed values; the report rebuilds from its CSV."""

import math

import numpy as np
import pandas as pd
import pytest

from ioda.report.cli import main as report_main
from ioda.report.stats import compare, correlation, jzs_bayes_factor, mean_ci


@pytest.mark.parametrize(("t", "nx", "ny", "published"), [(3.5, 20, 20, 26.743), (3.5, 20, None, 17.185)])
def test_jzs_bayes_factor_matches_published_values(t, nx, ny, published):
    # Published in the documentation of pingouin.bayesfactor_ttest, whose default r is 0.707.
    assert jzs_bayes_factor(t, nx, ny, r=0.707) == pytest.approx(published, abs=5e-4)


def test_bayes_factor_favours_the_null_for_t_zero():
    assert jzs_bayes_factor(0.0, 30, 30) < 1 / 3


def test_t_test_matches_a_hand_computation():
    # means 2.5 and 4.5, pooled variance 5/3, se = sqrt(5/3 * (1/4 + 1/4)) = sqrt(5/6)
    c = compare([1, 2, 3, 4], [3, 4, 5, 6])
    assert c.t == pytest.approx(-2 / math.sqrt(5 / 6))
    assert c.p == pytest.approx(0.070988, abs=1e-5)  # two-sided, df = 6
    assert c.bf10 == pytest.approx(jzs_bayes_factor(c.t, 4, 4))


def test_groups_without_spread_give_no_test():
    c = compare([1, 1, 1], [1, 1, 1])
    assert math.isnan(c.t) and math.isnan(c.p)


def test_mean_ci_matches_a_hand_computation():
    mean, half = mean_ci([1, 2, 3, 4, float("nan")])
    # sd = 1.290994, se = 0.645497, t(0.975, 3) = 3.182446
    assert mean == 2.5
    assert half == pytest.approx(3.182446 * 0.645497, rel=1e-5)


def test_correlation_of_a_perfect_line_and_of_noise():
    r, p, n = correlation([1, 2, 3, 4], [2, 4, 6, 8])
    assert r == pytest.approx(1.0) and n == 4
    r, _, _ = correlation([1, 2, 3, 4], [1, -1, 1, -1])
    assert r == pytest.approx(-0.4472136, rel=1e-6)


@pytest.fixture
def small_csv(tmp_path):
    rows = []
    for condition, successes in (("rl", [1, 0, 0, 1]), ("ioda", [1, 1, 1, 0])):
        for i, s in enumerate(successes):
            rows.append({"job": condition, "task": "nav2d", "variant": "leave_penalty",
                         "level": "near", "user": "auto", "condition": condition,
                         "detector": "deep_svdd", "metric": "l1", "search": "kdtree", "seed": 0,
                         "episode": i, "success": bool(s), "score": float(s),
                         "steps": 100 + 10 * i, "ioda_ms_per_step": 0.05,
                         "expectation_deviation": 0.1 * (2 - s)})
    path = tmp_path / "results.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_report_rebuilds_from_the_csv_alone(small_csv, capsys):
    assert report_main([str(small_csv)]) == 0
    text = (small_csv.parent / "report.md").read_text()
    assert "| ioda/deep_svdd/l1/kdtree | 4 |" in text and "| rl | 4 |" in text
    c = compare([1, 1, 1, 0], [1, 0, 0, 1])
    assert f"| {c.t:.3g} | {c.p:.3g} | {c.bf10:.3g} |" in text
    assert "Pearson r = -1" in text  # deviation is exactly 0.1 * (2 - success)
    picture = small_csv.parent / "nav2d_variant_leave_penalty__level_near__user_auto_score.png"
    assert picture.stat().st_size > 0


def test_report_of_an_empty_directory_fails_clearly(tmp_path, capsys):
    assert report_main([str(tmp_path)]) == 2
    assert "no readable job results" in capsys.readouterr().err


def test_two_constant_groups_that_differ_are_infinitely_apart():
    c = compare([1, 1, 1], [0, 0, 0])
    assert c.t == math.inf and c.p == 0.0 and c.bf10 == math.inf


# -- aggregates over runs and tasks (Agarwal et al. 2021) ------------------------------


def test_iqm_cuts_a_quarter_from_each_end():
    from ioda.report.aggregate import iqm

    assert iqm([0, 0, 1, 5, 9, 100, 100, 100]) == pytest.approx(28.75)  # mean of 1, 5, 9, 100
    assert iqm([1, 2, 3, 4, 5, 6, 7]) == pytest.approx(4.0)  # floor(7 / 4) = 1 cut each end
    assert math.isnan(iqm([]))


def test_stratified_bootstrap_matches_the_exact_distribution():
    from ioda.report.aggregate import pooled_mean, stratified_bootstrap_ci

    # Two tasks with runs {0, 1}: a redrawn task mean is 0, 1/2, 1 w.p. 1/4, 1/2, 1/4, so
    # the pooled mean is 0, 1/4, 1/2, 3/4, 1 w.p. 1/16, 4/16, 6/16, 4/16, 1/16: its
    # quartiles are 1/4 and 3/4.
    point, low, high = stratified_bootstrap_ci([[0, 1], [0, 1]], pooled_mean, reps=4000,
                                               confidence=0.5, seed=1)
    assert (point, low, high) == (0.5, 0.25, 0.75)


def test_stratified_bootstrap_redraws_runs_within_each_task_only():
    from ioda.report.aggregate import pooled_mean, stratified_bootstrap_ci

    # Every redraw keeps three runs of each task, so the pooled mean is always 1/2;
    # an unstratified bootstrap would spread it.
    assert stratified_bootstrap_ci([[0, 0, 0], [1, 1, 1]], pooled_mean, reps=200) == (0.5, 0.5, 0.5)
    again = stratified_bootstrap_ci([[0, 1, 2], [3, 5]], reps=300, seed=4)
    assert again == stratified_bootstrap_ci([[0, 1, 2], [3, 5]], reps=300, seed=4)
    with pytest.raises(ValueError, match="NaN"):
        stratified_bootstrap_ci([[0, float("nan")]])


def test_performance_profile_weights_each_task_equally():
    from ioda.report.aggregate import performance_profile

    profile = performance_profile([[0.2, 0.6, 0.7, 0.9], [0.1, 0.3]], [0.0, 0.25, 0.65, 1.0])
    # task 1: 4/4, 3/4, 2/4, 0; task 2: 2/2, 1/2, 0, 0
    assert profile.tolist() == pytest.approx([1.0, 0.625, 0.25, 0.0])


def test_nested_mean_ci_counts_each_seed_once():
    from ioda.report.aggregate import nested_mean_ci

    values = [1, 3, 5, 7, 9, 11, float("nan")]
    seeds = [0, 0, 1, 2, 2, 2, 1]
    mean, half, n = nested_mean_ci(values, seeds)
    # seed means 2, 5, 9: mean 16/3, sd 3.511885, se 2.027588, t(0.975, 2) = 4.302653
    assert n == 3 and mean == pytest.approx(16 / 3)
    assert half == pytest.approx(4.302653 * 2.027588, rel=1e-5)


# -- the leaderboard --------------------------------------------------------------------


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


def test_leaderboard_ranks_by_iqm_and_names_separated_pairs(leaderboard_frame, tmp_path):
    from ioda.report.leaderboard import build, explain, section

    entries, keys = build(leaderboard_frame, "nav2d", "score", reps=300)
    assert [e.detector for e in entries] == ["good", "middling", "bad"]
    assert keys == ["variant", "level"] and entries[0].runs == 8
    assert entries[0].iqm[1] > entries[1].iqm[2]  # the CIs do not overlap
    assert "misses most unfamiliar states" in explain(entries[2], 3, entries)
    lines = "\n".join(section(leaderboard_frame, "nav2d", "score", tmp_path))
    assert "| 1 | `good` | 8 |" in lines and "`good` > `bad`" in lines
    assert (tmp_path / "nav2d_profile.png").stat().st_size > 0


def test_the_report_of_a_detector_sweep_holds_the_leaderboard(leaderboard_frame, tmp_path):
    csv_path = tmp_path / "results.csv"
    leaderboard_frame.to_csv(csv_path, index=False)
    assert report_main([str(csv_path)]) == 0
    text = (tmp_path / "report.md").read_text()
    assert "### Leaderboard: detectors under IODA" in text
    assert "across policy seeds" in text and "| seeds |" in text


def test_a_lower_is_better_leaderboard_ranks_the_lowest_first(leaderboard_frame, tmp_path):
    """pour_error: the detector with the lowest error is first, its gaps and profile too."""
    from ioda.report.leaderboard import build, explain, section

    frame = leaderboard_frame.assign(task="pour", pour_error=lambda f: 340 * (1 - f["score"]),
                                     tip=1.0).drop(columns=["score", "variant"])
    entries, _ = build(frame, "pour", "pour_error", reps=300)
    assert [e.detector for e in entries] == ["good", "middling", "bad"]
    assert entries[0].iqm[0] < entries[1].iqm[0] < entries[2].iqm[0]
    assert "against" in explain(entries[2], 3, entries)
    lines = "\n".join(section(frame, "pour", "pour_error", tmp_path))
    assert "`good` < `bad`" in lines and "(lower is better)" in lines
    assert "`good` > `bad`" not in lines
    assert (tmp_path / "pour_profile.png").stat().st_size > 0


def test_a_leaderboard_of_one_seed_per_setting_claims_no_separation(leaderboard_frame, tmp_path):
    from ioda.report.leaderboard import section

    one_seed = leaderboard_frame[leaderboard_frame["policy_seed"] == 0]
    lines = "\n".join(section(one_seed, "nav2d", "score", tmp_path))
    assert "Non-overlapping IQM CIs: not computed" in lines and "`good` > `bad`" not in lines


def test_a_pour_leaderboard_strata_are_level_and_user_and_it_tabulates_flags_per_setting(
        leaderboard_frame, tmp_path):
    """Two users make two settings per level; no success column where the task has none;
    the share flagged and an asked-for column get a per-setting table each."""
    from ioda.report.leaderboard import build, section

    frame = leaderboard_frame.assign(task="pour", pour_error=lambda f: 340 * (1 - f["score"]),
                                     phase_deviation_m=lambda f: 1 - f["score"])
    frame = frame.drop(columns=["score", "variant", "success"])
    frame.loc[frame["episode"] == 2, "user"] = "reactive"
    frame["job"] = frame["job"] + "_" + frame["user"]
    entries, keys = build(frame, "pour", "pour_error", reps=100)
    assert keys == ["level", "user"]
    assert set(entries[0].by_setting) == {"far, reactive", "far, x_position",
                                          "sparse, reactive", "sparse, x_position"}
    text = "\n".join(section(frame, "pour", "pour_error", tmp_path,
                             columns=("phase_deviation_m",)))
    assert "| success |" not in text.split("\n\n")[2]
    assert "Mean `flagged_fraction` per setting" in text
    assert "Mean `phase_deviation_m` per setting" in text
    flagged = text.split("Mean `flagged_fraction` per setting")[1]
    assert "| `good` | 0.90 ± 0.00 |" in flagged


def test_a_detector_level_with_the_top_one_everywhere_is_not_said_to_trail_it(leaderboard_frame):
    from ioda.report.leaderboard import build, explain

    twin = leaderboard_frame[leaderboard_frame["detector"] == "good"].assign(
        detector="twin", job=lambda f: "twin_" + f["job"])
    entries, _ = build(pd.concat([leaderboard_frame, twin]), "nav2d", "score", reps=100)
    second = next(e for e in entries[:2] if e is not entries[0])
    assert "is not behind" in explain(second, 2, entries)
    assert "largest gap" in explain(entries[-1], len(entries), entries)


def test_the_leaderboard_page_joins_several_sweeps_without_mixing_their_jobs(
        leaderboard_frame, tmp_path):
    """Job numbers restart in each sweep: two CSVs make twice the runs, not merged ones."""
    from ioda.report.leaderboard import main

    first = leaderboard_frame[leaderboard_frame["level"] == "far"]
    second = leaderboard_frame[leaderboard_frame["level"] == "sparse"].assign(
        job=lambda f: f["job"].astype("category").cat.codes)  # 0, 1, ... as in a sweep
    first = first.assign(job=lambda f: f["job"].astype("category").cat.codes)
    paths = [tmp_path / "a.csv", tmp_path / "b.csv"]
    first.to_csv(paths[0], index=False)
    second.to_csv(paths[1], index=False)
    out = tmp_path / "page.md"
    assert main([*map(str, paths), "--out", str(out), "--img", str(tmp_path / "img"),
                 "--title", "Leaderboard: two sweeps", "--runs", str(tmp_path / "runs.csv")]) == 0
    text = out.read_text()
    assert text.startswith("# Leaderboard: two sweeps") and "| 1 | `good` | 8 |" in text
    assert len(pd.read_csv(tmp_path / "runs.csv")) == 24
