"""benchmarks/compare_sweeps.py: two sweeps compared job by job, timing columns aside."""

import importlib.util
from pathlib import Path

import numpy as np

from ioda.core.results import write_results

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "compare_sweeps.py"
spec = importlib.util.spec_from_file_location("compare_sweeps", SCRIPT)
compare_sweeps = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_sweeps)


def job(folder, detector, score, ms, trajectory):
    row = {"task": "nav2d", "condition": "ioda", "detector": detector, "seed": 0, "episode": 0,
           "score": score, "ioda_ms_per_step": ms, "trajectory": np.asarray(trajectory, float)}
    write_results(folder, [row], {"detector": detector})


def test_sweeps_in_another_order_with_other_timings_are_the_same(tmp_path):
    job(tmp_path / "a" / "0", "knn", 0.5, 1.0, [1, 2])
    job(tmp_path / "a" / "1", "never", 0.2, 2.0, [3, 4])
    job(tmp_path / "b" / "0", "never", 0.2, 9.0, [3, 4])  # other order, other timing
    job(tmp_path / "b" / "1", "knn", 0.5, 7.0, [1, 2])
    assert compare_sweeps.compare(tmp_path / "a", tmp_path / "b") == (2, [])
    assert compare_sweeps.main([str(tmp_path / "a"), str(tmp_path / "b")]) == 0


def test_a_changed_score_an_array_or_a_lone_job_is_named(tmp_path):
    job(tmp_path / "a" / "0", "knn", 0.5, 1.0, [1, 2])
    job(tmp_path / "a" / "1", "never", 0.2, 1.0, [3, 4])
    job(tmp_path / "b" / "0", "knn", 0.6, 1.0, [1, 2.5])
    job(tmp_path / "b" / "1", "always", 0.2, 1.0, [3, 4])
    paired, problems = compare_sweeps.compare(tmp_path / "a", tmp_path / "b")
    assert paired == 1
    text = "\n".join(problems)
    assert "column score differs" in text and "array trajectory_0 differs" in text
    assert "only in" in text and "'never'" in text and "'always'" in text
    assert compare_sweeps.main([str(tmp_path / "a"), str(tmp_path / "b")]) == 1
