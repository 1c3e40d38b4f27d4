"""Issue 24's findings about job folders: no complete result lost, no bad job kills the
report, nothing written outside the output folder. Each test failed on the code before."""

import json
import os
import subprocess
import sys
import zipfile

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from ioda import History, IODAError
from ioda.bench.app import JobRefused, guarded
from ioda.core.files import LOCK_NAME, FolderLocked, folder_lock
from ioda.core.results import (
    ConfigMismatch,
    collect,
    job_problem,
    read_complete,
    write_results,
)
from ioda.report.cli import main as report_main


def job(folder, score=1.0, config=None, **extra):
    rows = [{"task": "unregistered", "condition": "rl",
             "detector": "never", "metric": "l1", "search": "brute", "user": "auto", "seed": 0,
             "episode": i, "success": True, "score": score + i, "steps": 10,
             "trajectory": np.zeros((3, 2)), **extra} for i in range(2)]
    write_results(folder, rows, config if config is not None else {"episodes": 2, "seed": 0})
    return folder


# -- one bad job: the report skips it, naming it, and reports the rest ---------------------

def _break_summary(folder, text):
    (folder / "summary.json").write_text(text)


@pytest.mark.parametrize("text, reason", [
    ('{"summary": {"trials": 1e400}, "files": {}}', "out of range"),
    ("[" * 200_000 + "]" * 200_000, "nested too deep"),
    ('{"summary": {"trials": Infinity}, "files": {}}', "not a number JSON allows"),
    ('{"summary": {"trials": "2"}, "files": {}}', "non-negative integer"),
])
def test_a_hostile_summary_is_one_skipped_job_not_a_traceback(tmp_path, capsys, text, reason):
    job(tmp_path / "sweep" / "0")
    _break_summary(job(tmp_path / "sweep" / "1"), text)
    assert report_main([str(tmp_path / "sweep")]) == 0
    err = capsys.readouterr().err
    assert "skipped 1: summary.json is unreadable" in err and reason in err
    assert job_problem(tmp_path / "sweep" / "1").startswith("summary.json is unreadable")
    assert set(pd.read_csv(tmp_path / "sweep" / "report" / "results.csv")["job"]) == {0}


def test_resume_over_a_hostile_summary_runs_the_job_again(tmp_path):
    _break_summary(job(tmp_path / "j"), '{"summary": {"trials": 1e400}, "files": {}}')
    assert read_complete(tmp_path / "j", {"episodes": 2, "seed": 0}) is None


def test_a_csv_field_over_128_kib_is_one_skipped_job(tmp_path, capsys):
    job(tmp_path / "sweep" / "0")
    job(tmp_path / "sweep" / "1", note="x" * 140_000)
    assert "field larger than field limit" in job_problem(tmp_path / "sweep" / "1")
    assert report_main([str(tmp_path / "sweep")]) == 0
    assert "skipped 1: results.csv is not a CSV ioda writes" in capsys.readouterr().err


def test_a_history_whose_header_declares_more_than_the_file_holds_is_refused(tmp_path):
    """A header declaring 8 GB made History.load allocate it up front."""
    path = tmp_path / "bomb.npz"
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**9, 1)}
    body = bytearray()
    np.lib.format.write_array_header_1_0(_Sink(body), header)  # magic and header
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("states.npy", bytes(body) + np.zeros(100).tobytes())
    with pytest.raises(IODAError, match=r"bomb.npz is not a readable history file: array "
                                        r"'states.npy' declares shape \(1000000000, 1\)"):
        History.load(path)


def test_an_npy_history_whose_header_declares_more_than_the_file_holds_is_refused(tmp_path):
    path = tmp_path / "bomb.npy"
    body = bytearray()
    np.lib.format.write_array_header_1_0(_Sink(body), {"descr": "<f8", "fortran_order": False,
                                                       "shape": (10**9, 2)})
    path.write_bytes(bytes(body) + np.zeros(10).tobytes())
    with pytest.raises(IODAError, match=r"bomb.npy is not a readable history file: its header "
                                        r"declares shape \(1000000000, 2\)"):
        History.load(path)
    np.save(tmp_path / "fine.npy", np.ones((4, 2)))
    assert len(History.load(tmp_path / "fine.npy")) == 4


def test_a_history_within_bounds_but_over_the_limit_is_refused(tmp_path, monkeypatch):
    from ioda.core import files

    History(np.zeros((1000, 4))).save(tmp_path / "h.npz")
    monkeypatch.setattr(files, "NPZ_LIMIT", 1000)
    with pytest.raises(IODAError, match="declare more than 1000 bytes"):
        files.read_npz(tmp_path / "h.npz", "history", limit=files.NPZ_LIMIT)
    assert len(History.load(tmp_path / "h.npz")) == 1000  # the default limit holds it


def test_a_job_whose_arrays_declare_more_than_they_hold_is_one_skipped_job(tmp_path, capsys):
    """A received folder can carry digests that match a crafted trajectories.npz."""
    import hashlib

    job(tmp_path / "sweep" / "0")
    bad = job(tmp_path / "sweep" / "1")
    body = bytearray()
    np.lib.format.write_array_header_1_0(_Sink(body), {"descr": "<f8", "fortran_order": False,
                                                       "shape": (10**9,)})
    with zipfile.ZipFile(bad / "trajectories.npz", "w") as archive:
        archive.writestr("trajectory_0.npy", bytes(body) + bytes(80))
    data = (bad / "trajectories.npz").read_bytes()
    document = json.loads((bad / "summary.json").read_text())
    document["files"]["trajectories.npz"] = {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    (bad / "summary.json").write_text(json.dumps(document))
    assert "trajectories.npz is not an archive ioda writes" in job_problem(bad)
    assert report_main([str(tmp_path / "sweep")]) == 0
    assert "skipped 1: trajectories.npz is not an archive ioda writes" in capsys.readouterr().err


class _Sink:
    def __init__(self, buffer):
        self.buffer = buffer

    def write(self, data):
        self.buffer.extend(data)


# -- no complete result lost -----------------------------------------------------------------

def test_a_rerun_that_fails_writing_keeps_the_old_job_whole(tmp_path, monkeypatch):
    """A full disk used to strike after results.csv was replaced: the old job was lost."""
    folder = job(tmp_path / "j", score=1.0)
    before = (folder / "results.csv").read_bytes()

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", full_disk)
    with pytest.raises(OSError, match="No space left"):
        job(folder, score=5.0)
    assert job_problem(folder) is None and (folder / "results.csv").read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == ["results.csv", "summary.json",
                                                         "trajectories.npz"]


def test_another_writer_landing_between_the_steps_is_not_taken_for_this_job(tmp_path, monkeypatch):
    """The digests were read back from disk: a file another writer put there in between
    was recorded as this job's, and the mixed job passed as whole."""
    from ioda.core import files

    replace = os.replace

    def then_another_writer(src, dst):
        replace(src, dst)
        if str(dst).endswith("results.csv"):
            with open(dst, "w") as f:
                f.write("episode,score\n0,99.0\n1,98.0\n")

    monkeypatch.setattr(files.os, "replace", then_another_writer)
    folder = job(tmp_path / "j")
    monkeypatch.undo()
    assert job_problem(folder) == ("results.csv is not the file summary.json recorded "
                                   "(truncated or changed)")


def test_resume_refuses_a_complete_job_of_another_config_naming_where_they_differ(tmp_path):
    folder = job(tmp_path / "0", config={"episodes": 2, "detector": {"name": "knn", "k": 5}})
    with pytest.raises(ConfigMismatch, match=r"differs at detector.name: 'knn' \(kept\) -> "
                                             r"'never' \(this run\); detector.k: 5 \(kept\) -> "
                                             r"'<absent>' \(this run\)"):
        read_complete(folder, {"episodes": 2, "detector": {"name": "never"}})
    cfg = OmegaConf.create({"resume": True})
    with pytest.raises(JobRefused, match=r"holds a complete job of another config") as refused:
        with guarded(cfg, folder):
            pass
    assert isinstance(refused.value.__cause__, ConfigMismatch)
    assert job_problem(folder) is None and not (folder / LOCK_NAME).exists()


def test_a_second_writer_of_a_job_folder_is_refused_naming_the_holder(tmp_path):
    cfg = OmegaConf.create({"resume": False})
    with folder_lock(tmp_path / "0") as holder:
        record = json.loads((tmp_path / "0" / LOCK_NAME).read_text())
        assert record["pid"] == os.getpid() and record["host"] and record["started"]
        with pytest.raises(JobRefused, match=rf"being written by process {os.getpid()} on "
                                             rf"'{holder['host']}' since ") as refused:
            with guarded(cfg, tmp_path / "0"):
                pass
        assert isinstance(refused.value.__cause__, FolderLocked)
    assert not (tmp_path / "0" / LOCK_NAME).exists()
    with guarded(cfg, tmp_path / "0"):  # released: the next writer gets it
        assert (tmp_path / "0" / LOCK_NAME).exists()


def test_a_lock_left_by_a_process_that_is_gone_is_taken_over(tmp_path, caplog):
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    with folder_lock(tmp_path):
        stale = json.loads((tmp_path / LOCK_NAME).read_text())
    (tmp_path / LOCK_NAME).write_text(json.dumps({**stale, "pid": int(done.stdout)}))
    with folder_lock(tmp_path) as mine:
        assert mine["pid"] == os.getpid()
    assert "which is gone" in caplog.text


def test_a_job_folder_that_is_a_symlink_is_refused(tmp_path):
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / "0").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(IODAError, match=r"job folder .*/sweep/0' is a symlink to"):
        with guarded(OmegaConf.create({"resume": False}), tmp_path / "sweep" / "0"):
            pass
    assert list((tmp_path / "elsewhere").iterdir()) == []


# -- ioda-report writes only into its own folder ---------------------------------------------

def test_a_report_folder_that_is_a_symlink_is_refused(tmp_path, capsys):
    job(tmp_path / "sweep" / "0")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "sweep" / "report").symlink_to(tmp_path / "elsewhere")
    assert report_main([str(tmp_path / "sweep")]) == 2
    assert "is a symlink to" in capsys.readouterr().err
    assert list((tmp_path / "elsewhere").iterdir()) == []


def test_report_out_into_the_job_itself_is_refused(tmp_path, capsys):
    folder = job(tmp_path / "j")
    before = (folder / "results.csv").read_bytes()
    assert report_main([str(folder), "--out", str(folder)]) == 2
    assert "would replace its own" in capsys.readouterr().err
    assert (folder / "results.csv").read_bytes() == before and job_problem(folder) is None


def test_report_on_a_foreign_csv_names_the_missing_columns(tmp_path, capsys):
    pd.DataFrame({"a": [1, 2]}).to_csv(tmp_path / "other.csv", index=False)
    assert report_main([str(tmp_path / "other.csv")]) == 2
    assert "lacks the column(s) 'job', 'task', 'condition'" in capsys.readouterr().err


def test_collect_still_reads_every_good_job(tmp_path):
    job(tmp_path / "a")
    job(tmp_path / "b", score=3.0)
    assert collect(tmp_path)["score"].tolist() == [1.0, 2.0, 3.0, 4.0]


def _bench_cfg():
    return OmegaConf.create({"task": {"name": "nav2d", "variant": "return"}, "condition": {"name": "rl"},
                             "detector": {"name": "knn"}, "metric": {"name": "l1"},
                             "search": {"name": "kdtree"}, "user": {"name": "noisy"}, "seed": 3,
                             "resume": False})


def test_a_refused_sweep_job_is_recorded_beside_its_folder_and_cleared_once_it_runs(tmp_path):
    """The record names the job's config and the refusal; the refused folder is not touched."""
    from ioda.bench.app import _record_refusal, refusal_folder

    cfg = _bench_cfg()
    with folder_lock(tmp_path / "0"):
        with pytest.raises(JobRefused) as refused:
            with guarded(cfg, tmp_path / "0"):
                pass
        _record_refusal(cfg, str(tmp_path / "0"), refused.value)
    assert refusal_folder(tmp_path / "0") == tmp_path / "0.refused"
    record = json.loads((tmp_path / "0.refused" / "error.json").read_text())
    assert record["columns"].items() >= {"task": "nav2d", "variant": "return", "condition": "rl",
                                         "detector": "knn", "metric": "l1", "search": "kdtree",
                                         "user": "noisy", "seed": 3}.items()
    assert record["error"].startswith("JobRefused: ") and "is being written by process" in record["error"]
    assert sorted(p.name for p in (tmp_path / "0").iterdir()) == []
    with guarded(cfg, tmp_path / "0"):  # the job may run now: the record of its refusal goes
        assert not (tmp_path / "0.refused").exists()


def test_a_refusal_record_that_would_be_written_through_a_symlink_is_only_listed(tmp_path):
    from ioda.bench.app import _record_refusal
    from ioda.bench.callbacks import SweepFailures

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / "0.refused").symlink_to(elsewhere)
    SweepFailures.failed.clear()
    try:
        _record_refusal(_bench_cfg(), str(tmp_path / "sweep" / "0"), JobRefused("held"))
        assert SweepFailures.failed == [f"0: JobRefused: held (not recorded: "
                                        f"{str(tmp_path / 'sweep' / '0.refused')!r} is a symlink)"]
    finally:
        SweepFailures.failed.clear()
    assert list(elsewhere.iterdir()) == []
