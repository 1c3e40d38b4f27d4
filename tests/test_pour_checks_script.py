"""benchmarks/pour_checks.py: paired-trial differences between two pour sweeps."""

import subprocess
import sys
from pathlib import Path

import pandas as pd

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "pour_checks.py"


def trials(**columns):
    """Rows of the pour task for users x policy seeds x 2 episodes, plus ``columns``."""
    rows = [{"task": "pour", "user": user, "policy_seed": seed, "episode": episode,
             "pour_error": 100.0 + 10 * seed + episode, "time_on_task": 20.0, "beads_lost": 5,
             "phase_deviation_m": 0.1, "error": "", **columns}
            for user in ("expectation", "reactive") for seed in (0, 1) for episode in (0, 1)]
    return pd.DataFrame(rows)


def test_pairs_trials_and_reports_the_largest_difference(tmp_path):
    paper = pd.concat([trials(condition="rl"), trials(condition="ioda")])
    paper.loc[(paper["condition"] == "ioda") & (paper["episode"] == 1), "pour_error"] += 7.0
    board = pd.concat([trials(condition="ioda", detector=d, level=level)
                       for d in ("never", "deep_svdd") for level in ("study", "tilt110", "tilt45")])
    board.loc[board["level"] == "tilt45", "pour_error"] = 340.0
    board.loc[board["level"] == "tilt110", "time_on_task"] = 25.0  # another path, same pour
    paths = [tmp_path / "paper.csv", tmp_path / "board.csv"]
    paper.to_csv(paths[0], index=False)
    board.to_csv(paths[1], index=False)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, str(SCRIPT), *map(str, paths), "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    table = pd.read_csv(out / "pour_checks.csv").set_index("check")
    never = table.loc["never at study vs the paper run's rl"]
    assert never["paired trials"] == 8 and never["pour_error"] == 0.0
    assert table.loc["deep_svdd at study vs the paper run's ioda", "pour_error"] == 7.0
    same = table.loc["levels study and tilt110, every detector: the same pour error"]
    assert same["paired trials"] == 16 and same["time_on_task"] == 5.0
    assert not any("tilt45" in check for check in table.index)
