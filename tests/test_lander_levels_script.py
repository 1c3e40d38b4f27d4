"""benchmarks/lander_levels.py: per-seed CIs, the rl-vs-IODA verdicts, unpaired and paired."""

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "lander_levels.py"


def rows(condition, per_seed_score, crashed=0.0):
    """Two episodes per policy seed at level far, the seed's score as given."""
    return [{"task": "lander", "level": "far", "condition": condition, "detector": "deep_svdd",
             "policy_seed": seed, "episode": e, "score": score, "success": float(score > 0.5),
             "crashed": crashed}
            for seed, score in enumerate(per_seed_score) for e in range(2)]


def test_a_shift_on_every_policy_is_paired_better_though_the_arms_cis_overlap(tmp_path):
    rl = [0.1, 0.3, 0.5, 0.7, 0.9]  # policies differ a lot: wide unpaired CIs
    ioda = [s + 0.05 for s in rl]  # every policy gains 0.05
    frame = pd.DataFrame(rows("rl", rl) + rows("ioda", ioda, crashed=0.5))
    frame.to_csv(tmp_path / "results.csv", index=False)
    done = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "results.csv"),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    verdict = pd.read_csv(tmp_path / "out" / "lander_levels_verdict.csv").iloc[0]
    assert verdict["score_verdict"] == "overlap"
    assert verdict["score_paired"] == pytest.approx(0.05) and verdict["score_paired_verdict"] == "better"
    assert verdict["crashed_paired_verdict"] == "costs"  # more crashes under IODA
    assert "| far | " in (tmp_path / "out" / "lander_levels.md").read_text()
