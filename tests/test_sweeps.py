"""Real Hydra multiruns of ioda-bench in a subprocess: joblib, resume, failures, submitit."""

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from ioda.report.cli import main as report_main

FAST = ["episodes=1", "task.history_rollouts=40", "task.max_steps=60", "progress=false"]


def bench(tmp_path, *overrides):
    command = [sys.executable, "-m", "ioda.bench.app", "-m", *FAST,
               f"hydra.sweep.dir={tmp_path / 'sweep'}", f"cache_dir={tmp_path / 'cache'}", *overrides]
    return subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path)


def summaries(tmp_path):
    return sorted((tmp_path / "sweep").glob("*/summary.json"))


def test_joblib_multirun_then_resume(tmp_path):
    done = bench(tmp_path, "condition=rl,stop", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2")
    assert done.returncode == 0, done.stderr[-3000:]
    assert len(summaries(tmp_path)) == 2
    stamps = [p.stat().st_mtime_ns for p in summaries(tmp_path)]
    again = bench(tmp_path, "condition=rl,stop", "resume=true")
    assert again.returncode == 0, again.stderr[-3000:]
    assert "already holds complete results; skipped" in again.stdout + again.stderr
    assert [p.stat().st_mtime_ns for p in summaries(tmp_path)] == stamps


def test_a_failing_job_is_recorded_the_others_still_report_and_the_sweep_exits_1(tmp_path):
    done = bench(tmp_path, "condition=rl", "task.variant=bogus,leave_penalty")
    assert done.returncode == 1, done.stderr[-3000:]
    assert "1 job(s) of the sweep failed" in done.stdout
    assert "0: IODAError: unknown nav2d variant 'bogus'" in done.stdout
    errors = list((tmp_path / "sweep").glob("*/error.json"))
    assert len(summaries(tmp_path)) == 1 and len(errors) == 1
    assert "unknown nav2d variant 'bogus'" in json.loads(errors[0].read_text())["error"]
    assert report_main([str(tmp_path / "sweep")]) == 0
    collected = pd.read_csv(tmp_path / "sweep" / "report" / "results.csv")
    assert set(collected["variant"]) == {"leave_penalty", "bogus"}
    report = (tmp_path / "sweep" / "report" / "report.md").read_text()
    assert "Failed jobs" in report and "unknown nav2d variant 'bogus'" in report
    assert "![nav2d: nav2d_fig2](nav2d_fig2.png)" in report
    assert (tmp_path / "sweep" / "report" / "nav2d_fig2.png").stat().st_size > 0


@pytest.mark.slow
def test_submitit_local_runs_the_cluster_code_path(tmp_path):
    done = bench(tmp_path, "condition=rl,ioda", "detector=knn", "hydra/launcher=submitit_local",
                 "hydra.launcher.timeout_min=10")
    assert done.returncode == 0, done.stderr[-3000:]
    assert len(summaries(tmp_path)) == 2


def test_a_native_crash_in_one_job_is_recorded_and_the_sweep_goes_on(tmp_path):
    """A detector whose fit aborts the process (as a failed C++ assertion does)."""
    site = tmp_path / "site"
    (site / "ioda_abort-0.1.dist-info").mkdir(parents=True)
    (site / "ioda_abort.py").write_text(
        "import os\nimport ioda\n\n"
        "class Abort(ioda.Detector):\n    name = 'abort'\n\n"
        "    def _fit(self, X):\n        os.abort()\n\n"
        "    def _score(self, X):\n        return X[:, 0]\n\n"
        "@ioda.hookimpl\ndef register_detectors():\n    return [Abort]\n")
    (site / "ioda_abort-0.1.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: ioda-abort\nVersion: 0.1\n")
    (site / "ioda_abort-0.1.dist-info" / "entry_points.txt").write_text("[ioda]\nabort = ioda_abort\n")
    command = [sys.executable, "-m", "ioda.bench.app", "-m", *FAST, "condition=ioda",
               "detector=abort,knn", f"hydra.sweep.dir={tmp_path / 'sweep'}",
               f"cache_dir={tmp_path / 'cache'}"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), *sys.path])}
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert done.returncode == 1, done.stderr[-3000:]
    (error,) = (tmp_path / "sweep").glob("*/error.json")
    assert "signal SIGABRT" in json.loads(error.read_text())["error"]
    assert len(summaries(tmp_path)) == 1  # the knn job ran after the crash


# -- the sweep's process: jobs in forked children that start with what earlier jobs imported --


def _import_and_note(module, path):
    import importlib

    path.write_text(json.dumps({"had_it": module in sys.modules}))
    importlib.import_module(module)


def test_a_sweep_process_imports_what_a_job_imported_so_the_next_job_starts_with_it(tmp_path):
    from ioda.bench.app import in_child

    module = "wave"  # a stdlib module nothing in ioda or its tests imports
    if module in sys.modules:
        pytest.skip(f"{module} is already imported in this process")
    assert in_child(_import_and_note, module, tmp_path / "first.json") == 0
    assert json.loads((tmp_path / "first.json").read_text()) == {"had_it": False}
    assert module in sys.modules  # the parent learnt it from the child
    assert in_child(_import_and_note, module, tmp_path / "second.json") == 0
    assert json.loads((tmp_path / "second.json").read_text()) == {"had_it": True}


def _abort():
    import faulthandler

    faulthandler.disable()  # pytest's handler would print every thread's stack
    os.abort()


def test_a_job_killed_by_a_signal_returns_minus_the_signal_and_teaches_nothing():
    import signal

    from ioda.bench.app import in_child

    before = set(sys.modules)
    assert in_child(_abort) == -signal.SIGABRT
    assert set(sys.modules) - before <= {"torch"}  # only what every job preloads


def _threads_of_a_run(path):
    import torch

    from ioda.bench.compose import compose
    from ioda.bench.run import Run

    Run(compose("config", ["condition=rl", "cache_dir=null", *FAST]))
    path.write_text(str(torch.get_num_threads()))


def test_a_job_runs_on_one_torch_thread_though_its_parent_preloaded_torch(tmp_path):
    import torch

    from ioda.bench.app import in_child

    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        assert in_child(_threads_of_a_run, tmp_path / "threads") == 0
    finally:
        torch.set_num_threads(threads)
    assert (tmp_path / "threads").read_text() == "1"
