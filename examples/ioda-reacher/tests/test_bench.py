"""A whole ioda-bench run of the reacher composes, runs and writes results, reproducibly."""

import csv
import json

import pytest
from ioda.bench.app import run


def read_rows(out):
    with open(out / "results.csv") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_each_condition_runs_and_writes_complete_results(cfg_of, tmp_path, condition):
    summary = run(cfg_of(f"condition={condition}"), tmp_path / "out")
    rows = read_rows(tmp_path / "out")
    assert len(rows) == 2 and {r["condition"] for r in rows} == {condition}
    assert {"final_distance", "success", "min_distance", "steps_to_reach", "ood_fraction",
            "stopped_fraction", "expectation_deviation"} <= set(rows[0])
    assert all(r["steps"] == "50" and r["end"] == "truncated" for r in rows)
    assert 0 <= summary["final_distance"] < 0.5
    assert summary["expectation_deviation"] is not None
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert saved["summary"] == summary and saved["config"]["task"]["name"] == "reacher"
    if condition != "ioda":
        assert summary["ood_fraction"] == 0
    if condition != "stop":
        assert summary["stopped_fraction"] == 0


def test_the_same_seed_gives_the_same_results(cfg_of, tmp_path):
    args = ("condition=ioda", "user.noise=0.3", "user.lag_steps=2")
    run(cfg_of(*args), tmp_path / "a")
    run(cfg_of(*args), tmp_path / "b")
    run(cfg_of(*args, "seed=1"), tmp_path / "c")
    columns = ("final_distance", "min_distance", "ood_fraction", "expectation_deviation")
    a, b, c = (read_rows(tmp_path / x) for x in "abc")
    assert [[r[k] for k in columns] for r in a] == [[r[k] for k in columns] for r in b]
    assert [r["final_distance"] for r in a] != [r["final_distance"] for r in c]
