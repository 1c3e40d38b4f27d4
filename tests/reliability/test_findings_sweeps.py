"""Issue 24, through real ``ioda-bench`` multiruns: resume with another config silently
replaced job 0, and a second sweep into a folder being written replaced its jobs. Both
failed on the code before (each exited 0)."""

import json
import os
import subprocess
import sys

import pytest

from ioda.core.files import LOCK_NAME, folder_lock

FAST = ["episodes=1", "task.history_rollouts=40", "task.max_steps=60", "progress=false"]
pytestmark = pytest.mark.slow  # real subprocess sweeps, about 15 s each


def bench(tmp_path, *overrides):
    command = [sys.executable, "-m", "ioda.bench.app", "-m", *FAST,
               f"hydra.sweep.dir={tmp_path / 'sweep'}", f"cache_dir={tmp_path / 'cache'}", *overrides]
    return subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path)


def _summaries(tmp_path):
    return {p.parent.name: p.read_bytes() for p in sorted((tmp_path / "sweep").glob("*/summary.json"))}


def _refused(tmp_path):
    """The refused jobs' records: {job: error}, each beside (never inside) its job folder."""
    return {p.parent.name: json.loads(p.read_text())["error"]
            for p in sorted((tmp_path / "sweep").glob("*.refused/error.json"))}


def test_resume_with_another_config_keeps_the_complete_jobs_and_says_why(tmp_path):
    """Each refused job fails alone: listed at the end, exit 1, and the sweep goes on.

    It used to stop the whole sweep at its first refusal (job 2 never ran)."""
    first = bench(tmp_path, "condition=rl,stop")
    assert first.returncode == 0, first.stderr[-3000:]
    kept = _summaries(tmp_path)
    again = bench(tmp_path, "condition=stop,rl,stop", "resume=true")
    assert again.returncode == 1, again.stderr[-3000:]
    out = again.stdout + again.stderr
    assert "condition.name: 'rl' (kept) -> 'stop' (this run)" in out
    assert "2 job(s) of the sweep failed:" in again.stdout
    assert "0.refused: JobRefused:" in again.stdout and "1.refused: JobRefused:" in again.stdout
    assert {k: v for k, v in _summaries(tmp_path).items() if k != "2"} == kept
    assert "2" in _summaries(tmp_path)  # the job after the refusals ran
    refused = _refused(tmp_path)
    assert sorted(refused) == ["0.refused", "1.refused"]
    assert refused["0.refused"].startswith("JobRefused: ") and "(kept) -> 'stop'" in refused["0.refused"]
    assert not list((tmp_path / "sweep").glob("[0-9]/error.json"))
    # Rerun as first run: nothing refused, the records of the refusals are gone, exit 0.
    settled = bench(tmp_path, "condition=rl,stop", "resume=true")
    assert settled.returncode == 0, settled.stdout[-3000:]
    assert _refused(tmp_path) == {} and not list((tmp_path / "sweep").glob("*.refused"))


def test_a_sweep_into_a_folder_another_process_writes_is_refused_naming_it(tmp_path):
    first = bench(tmp_path, "condition=rl")
    assert first.returncode == 0, first.stderr[-3000:]
    kept = _summaries(tmp_path)
    with folder_lock(tmp_path / "sweep" / "0"):
        holder = json.loads((tmp_path / "sweep" / "0" / LOCK_NAME).read_text())
        second = bench(tmp_path, "condition=stop", "seed=0,1")
    assert second.returncode == 1
    named = f"being written by process {os.getpid()} on '{holder['host']}'"
    assert named in second.stdout + second.stderr
    assert "1 job(s) of the sweep failed:" in second.stdout and "0.refused: JobRefused:" in second.stdout
    assert named in _refused(tmp_path)["0.refused"]
    assert _summaries(tmp_path)["0"] == kept["0"] and not (tmp_path / "sweep" / "0" / "error.json").exists()
    assert sorted(_summaries(tmp_path)) == ["0", "1"]  # the other job ran
