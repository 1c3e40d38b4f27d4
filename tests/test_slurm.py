"""A real SLURM cluster runs an ioda-bench sweep through ``hydra/launcher=slurm``.

Start the single-node cluster first (``sudo tools/slurm/start.sh``; ``stop.sh`` after).
"""

import re
import shutil
import subprocess
import sys
import time

import pandas as pd
import pytest

FAST = ["episodes=1", "task.history_rollouts=40", "task.max_steps=60", "progress=false"]
CONDITIONS = ("rl", "stop", "ioda")


def controller_answers() -> str | None:
    """None when a SLURM controller answers `sinfo`; else why not."""
    if shutil.which("sbatch") is None:
        return "no sbatch on PATH: start a cluster with sudo tools/slurm/start.sh"
    done = subprocess.run(["scontrol", "ping"], capture_output=True, text=True, timeout=60)
    if done.returncode != 0 or " is UP" not in done.stdout:
        answer = done.stdout.strip().splitlines()[:1] or [done.stderr.strip()]
        return f"no SLURM controller answers scontrol ping ({answer[0]}): " \
               "start one with sudo tools/slurm/start.sh"
    return None


pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("sbatch") is None,
                                                    reason="no sbatch on PATH: start a cluster with "
                                                           "sudo tools/slurm/start.sh")]


def test_a_slurm_sweep_runs_each_job_as_a_task_of_one_array_and_each_writes_its_results(tmp_path):
    why_not = controller_answers()
    if why_not:
        pytest.skip(why_not)
    sweep = tmp_path / "sweep"
    command = [sys.executable, "-m", "ioda.bench.app", "-m", *FAST, f"condition={','.join(CONDITIONS)}",
               "detector=knn", "hydra/launcher=slurm", "hydra.launcher.mem_gb=1",
               "hydra.launcher.timeout_min=10", f"hydra.sweep.dir={sweep}", f"cache_dir={tmp_path / 'cache'}"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    for job, condition in enumerate(CONDITIONS):
        results = pd.read_csv(sweep / str(job) / "results.csv")
        assert len(results) == 1 and set(results["condition"]) == {condition}
        assert (sweep / str(job) / "summary.json").is_file()
    # submitit's log of each array task names its SLURM job: one array, one task per job...
    logs = sorted((sweep / ".submitit").glob("*/*_log.out"))
    ids = {re.search(r"JobEnvironment\(job_id=(\d+)_(\d+)", log.read_text()).groups() for log in logs}
    (array,) = {array for array, _ in ids}
    assert sorted(int(task) for _, task in ids) == list(range(len(CONDITIONS)))
    # ...and SLURM's accounting says each task completed (the last may still be ending).
    expected = {f"{array}_{task}": "COMPLETED" for task in range(len(CONDITIONS))}
    for _ in range(120):
        states = dict(line.split("|") for line in subprocess.run(
            ["sacct", "-n", "-X", "-P", "-j", array, "-o", "JobID,State"],
            capture_output=True, text=True, check=True, timeout=60).stdout.split())
        if states == expected:
            break
        time.sleep(0.5)
    assert states == expected
