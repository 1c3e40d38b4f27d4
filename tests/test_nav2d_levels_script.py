"""benchmarks/nav2d_levels.py: per-seed CIs, the rl-vs-IODA verdict, never against rl."""

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "nav2d_levels.py"


def episodes(arm_success):
    """Rows of one setting: for each arm, seed -> the successes of its two episodes."""
    rows = []
    for (condition, detector), seeds in arm_success.items():
        for seed, successes in seeds.items():
            for episode, s in enumerate(successes):
                rows.append({"task": "nav2d", "variant": "return", "level": "far",
                             "condition": condition, "detector": detector, "metric": "l1",
                             "policy_seed": seed, "episode": episode, "success": s,
                             "score": 0.9 * s, "expectation_deviation": 1.0 - s,
                             "nn_expectation_deviation": 0.5})
    return pd.DataFrame(rows)


@pytest.fixture
def csv_files(tmp_path):
    rl = {0: [0, 0], 1: [1, 0], 2: [0, 0]}
    first = episodes({("rl", "deep_svdd"): rl, ("ioda", "deep_svdd"): {0: [1, 1], 1: [1, 1],
                                                                      2: [1, 0]}})
    second = episodes({("ioda", "never"): rl, ("ioda", "deep_svdd"): {0: [0, 0], 1: [0, 0]}})
    paths = [tmp_path / "a.csv", tmp_path / "b.csv"]
    first.to_csv(paths[0], index=False)
    second.to_csv(paths[1], index=False)
    return paths


def test_levels_table_by_hand(csv_files, tmp_path):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, str(SCRIPT), *map(str, csv_files), "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    table = pd.read_csv(out / "nav2d_levels.csv").set_index("arm")
    # rl's seed means 0, 0.5, 0: mean 1/6, sd 0.288675, se 0.166667, t(0.975, 2) = 4.302653
    assert table.loc["rl", "success"] == pytest.approx(1 / 6)
    assert table.loc["rl", "success_ci"] == pytest.approx(4.302653 * 0.166667, rel=1e-4)
    # the first file's IODA (Deep SVDD) rows win over the second's
    assert table.loc["ioda/deep_svdd", "success"] == pytest.approx(2.5 / 3)
    assert table.loc["ioda/deep_svdd", "seeds"] == 3
    verdict = pd.read_csv(out / "nav2d_levels_verdict.csv").iloc[0]
    # both CIs are +-0.717 (same spread): rl's reaches 0.88, IODA's starts at 0.12
    assert verdict["rl_high"] == pytest.approx(1 / 6 + 0.717, abs=1e-3)
    assert verdict["ioda_low"] == pytest.approx(2.5 / 3 - 0.717, abs=1e-3)
    assert not verdict["separated"]
    assert verdict["paired_episodes"] == 6 and verdict["never_minus_rl"] == 0.0
    h3 = pd.read_csv(out / "nav2d_levels_h3.csv").iloc[0]
    assert h3["r_expectation_deviation"] == pytest.approx(-1.0)  # deviation = 1 - success
    assert "| return | far | rl | 3 | 6 |" in (out / "nav2d_levels.md").read_text()
