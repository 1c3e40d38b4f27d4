"""benchmarks/power.py: paired draws of smaller leaderboards, each pair's power, sizes resolved."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "power.py"
spec = importlib.util.spec_from_file_location("power_script", SCRIPT)
power = importlib.util.module_from_spec(spec)
sys.modules["power_script"] = power
spec.loader.exec_module(power)

QUALITIES = {"known100": 1.0, "known90": 0.9, "known80": 0.8, "never": 0.0}


def frame(effect=1.0, noise=0.2, seeds=4, episodes=12, seed=0):
    """Episode rows: score = setting base + effect * quality + seed and episode terms + noise.

    The seed and episode terms are shared by every detector (a paired design).
    """
    rng = np.random.default_rng(seed)
    rows = []
    for level in ("mid", "far"):
        base = rng.uniform(0, 1)
        for s in range(seeds):
            seed_term = rng.normal(0, 0.1)
            for e in range(episodes):
                episode_term = rng.normal(0, 0.3)
                for detector, q in QUALITIES.items():
                    rows.append({"task": "nav2d", "condition": "ioda", "detector": detector,
                                 "variant": "return", "level": level, "policy_seed": 10 + s,
                                 "episode": e, "score": base + effect * q + seed_term
                                 + episode_term + rng.normal(0, noise)})
    return pd.DataFrame(rows)


def mean_ranker(width=2.0):
    """A stand-in statistic: runs less their setting's mean, averaged, +- width standard errors."""

    def ranker(runs):
        centred = runs["score"] - runs.groupby("level")["score"].transform("mean")
        out = {}
        for detector, values in centred.groupby(runs["detector"]):
            m, h = values.mean(), width * values.std() / np.sqrt(len(values))
            out[detector] = (m, m - h, m + h)
        return out

    return ranker


def test_grid_holds_every_episode_where_it_ran():
    f = frame()
    grid = power.Grid.from_frame(f)
    assert grid.keys == ["variant", "level"]
    assert grid.scores.shape == (4, 2, 4, 12) and not np.isnan(grid.scores).any()
    assert grid.seeds == [10, 11, 12, 13]
    row = f.iloc[7]
    d, s = grid.detectors.index(row["detector"]), grid.settings.index(("return", row["level"]))
    assert grid.scores[d, s, row["policy_seed"] - 10, row["episode"]] == row["score"]


def test_grid_refuses_results_without_what_it_needs():
    with pytest.raises(ValueError, match=r"lack the columns \['episode'\]"):
        power.Grid.from_frame(frame().drop(columns="episode"))
    with pytest.raises(ValueError, match="IODA episodes of one task"):
        power.Grid.from_frame(frame().assign(condition="rl"))


def test_a_draw_is_paired_across_detectors():
    # Without detector-specific noise, every run differs from known80's by the quality gap
    # alone: the same seeds and episodes were drawn for every detector.
    grid = power.Grid.from_frame(frame(effect=1.0, noise=0.0))
    runs = grid.draw(episodes=7, seeds=6, rng=np.random.default_rng(3))
    wide = runs.pivot_table(index=["level", "policy_seed"], columns="detector", values="score")
    assert wide.shape == (12, 4)
    assert np.allclose(wide["known100"] - wide["known80"], 0.2)
    assert np.allclose(wide["known90"] - wide["never"], 0.9)
    assert runs["job"].is_unique and set(runs["policy_seed"]) == set(range(6))
    # the runs vary: seeds and episodes were redrawn, not copied
    assert wide["known100"].std() > 0.05


def test_the_sweeps_seeds_are_drawn_without_replacement_up_to_their_number():
    f = frame(noise=0.0)
    f["score"] = f["policy_seed"].astype(float)  # a run's score names its policy seed
    grid = power.Grid.from_frame(f)
    rng = np.random.default_rng(0)
    for seeds in (2, 4):
        runs = grid.draw(episodes=3, seeds=seeds, rng=rng)
        for _, group in runs.groupby(["level", "detector"]):
            assert group["score"].is_unique and len(group) == seeds
    assert sorted(grid.draw(3, 4, rng)["score"].unique()) == [10, 11, 12, 13]
    beyond = grid.draw(episodes=3, seeds=9, rng=rng)
    assert beyond.groupby(["level", "detector"])["score"].nunique().max() <= 4
    assert len(beyond) == 9 * 2 * 4


def test_the_paired_difference_sees_through_variation_shared_by_both_detectors():
    # Policy seeds differ a lot, the same for every detector; known100 is better by a
    # little on every seed. Each detector's own CI is wide; the paired one is not.
    rows = []
    for level in ("mid", "far"):
        for s in range(5):
            for d, q in (("known100", 1.0), ("known90", 0.9), ("never", 0.0)):
                rows.append({"task": "nav2d", "condition": "ioda", "level": level,
                             "variant": "return", "detector": d, "policy_seed": s,
                             "job": f"{level}/{s}/{d}",
                             "score": 5.0 * q + 3.0 * s + 0.01 * (s % 2)})
    runs = pd.DataFrame(rows)
    pairs = [("known100", "known90", 10)]
    diff = power.paired_differences(runs, pairs, ["variant", "level"], reps=200)
    point, low, high = diff[("known100", "known90")]
    assert low > 0 and point == pytest.approx(low, abs=0.05) and high >= point
    wide = mean_ranker()(runs)
    assert wide["known100"][1] < wide["known90"][2]  # their own CIs overlap


def test_pairs_are_the_known_quality_detectors_better_first():
    assert power.pairs_of(["never", "known80", "known100", "known90"]) == [
        ("known100", "known90", 10), ("known100", "known80", 20), ("known90", "known80", 10)]
    assert power.quality("known95") == 95 and power.quality("knn") is None
    assert power.quality("regional90") == 90
    assert power.pairs_of(["known100", "known90", "regional90", "regional80"]) == [
        ("known100", "regional90", 10), ("known100", "known90", 10),
        ("known100", "regional80", 20), ("regional90", "regional80", 10)]


def test_power_grows_with_size_and_with_the_difference():
    grid = power.Grid.from_frame(frame(effect=3.0))
    table = power.power(grid, [(1, 2), (12, 4)], mean_ranker(), draws=40)
    small = table[table["episodes"] == 1].set_index(["better", "worse"])["separated"]
    large = table[table["episodes"] == 12].set_index(["better", "worse"])["separated"]
    assert (large >= small).all() and large.min() >= 0.9
    assert small.max() < 0.9
    assert small[("known100", "known80")] > small[("known100", "known90")]
    assert (table["reversed"] <= table["separated"]).all()


def test_power_counts_a_separation_in_the_wrong_order_as_reversed():
    f = frame(effect=-5.0, noise=0.0)  # the "better" detector scores far lower
    table = power.power(power.Grid.from_frame(f), [(12, 4)], mean_ranker(), draws=5)
    assert (table["separated"] == 0).all() and (table["reversed"] == 1).all()


def test_smallest_resolved_needs_every_larger_difference_resolved():
    rows = [
        # size (10, 5): 30 points resolved, 20 not by every pair, 10 resolved: 30 stands
        (10, 5, 30, 0.9), (10, 5, 20, 0.9), (10, 5, 20, 0.7), (10, 5, 10, 0.85),
        # size (20, 5): everything resolved down to 10
        (20, 5, 30, 1.0), (20, 5, 20, 0.95), (20, 5, 10, 0.8),
        # size (5, 3): nothing
        (5, 3, 30, 0.5), (5, 3, 10, 0.1),
    ]
    table = pd.DataFrame(rows, columns=["episodes", "seeds", "difference", "separated"]).assign(
        better="known100", worse="known90")
    sizes = power.smallest_resolved(table, threshold=0.8).set_index(["episodes", "seeds"])
    assert set(sizes["family"]) == {"known"}
    assert sizes.loc[(10, 5), "separated_smallest"] == 30
    assert sizes.loc[(20, 5), "separated_smallest"] == 10
    assert np.isnan(sizes.loc[(5, 3), "separated_smallest"])
    assert sizes.loc[(10, 5), "separated_least_power"] == 0.85
    best = power.smallest_size(sizes.reset_index(), difference=10)
    assert (best["episodes"], best["seeds"]) == (20, 5)
    assert power.smallest_size(sizes.reset_index(), difference=5) is None


def test_script_ranks_with_the_leaderboard_and_writes_its_tables(tmp_path):
    f = frame(effect=10.0, seeds=3, episodes=4)
    f.to_csv(tmp_path / "results.csv", index=False)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "results.csv"),
                           "--episodes", "2,4", "--seeds", "3", "--draws", "3", "--reps", "50",
                           "--out", str(out)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out / "power.csv")
    assert len(table) == 2 * 3 and set(table["episodes"]) == {2, 4}
    assert (table["separated"] == 1.0).all()  # 1 point of score per 10 of quality: plain
    assert (table["paired_separated"] == 1.0).all() and (table["paired_reversed"] == 0).all()
    sizes = pd.read_csv(out / "power_sizes.csv")
    assert sizes["separated_smallest"].tolist() == [10, 10]
    text = (out / "power.md").read_text()
    assert ("Smallest size resolving 10 points, known (separated): 2 episodes per job x 3 policy "
            "seeds.") in text
