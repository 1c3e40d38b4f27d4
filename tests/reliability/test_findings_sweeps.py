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


def test_resume_with_another_config_keeps_the_complete_jobs_and_says_why(tmp_path):
    first = bench(tmp_path, "condition=rl,stop")
    assert first.returncode == 0, first.stderr[-3000:]
    kept = _summaries(tmp_path)
    again = bench(tmp_path, "condition=stop,rl", "resume=true")
    assert again.returncode != 0
    assert "condition.name: 'rl' (kept) -> 'stop' (this run)" in again.stdout + again.stderr
    assert _summaries(tmp_path) == kept
    assert not list((tmp_path / "sweep").glob("*/error.json"))


def test_a_sweep_into_a_folder_another_process_writes_is_refused_naming_it(tmp_path):
    first = bench(tmp_path, "condition=rl")
    assert first.returncode == 0, first.stderr[-3000:]
    kept = _summaries(tmp_path)
    with folder_lock(tmp_path / "sweep" / "0"):
        holder = json.loads((tmp_path / "sweep" / "0" / LOCK_NAME).read_text())
        second = bench(tmp_path, "condition=stop")
    assert second.returncode != 0
    assert f"being written by process {os.getpid()} on '{holder['host']}'" in second.stdout + second.stderr
    assert _summaries(tmp_path) == kept and not (tmp_path / "sweep" / "0" / "error.json").exists()
