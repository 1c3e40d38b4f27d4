"""The latency benchmark's anchors (other exact k-d trees) run end to end and agree with brute force."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def test_anchors_mode_times_every_anchor_on_the_walks_and_each_is_exact(tmp_path):
    pytest.importorskip("pykdtree")
    pytest.importorskip("pynanoflann")
    done = subprocess.run(
        [sys.executable, str(BENCHMARKS / "latency.py"), "--anchors", "--sizes", "2e3", "--dims", "4,9",
         "--histories", "random-walk", "--walk-count", "3", "--walk-steps", "6", "--budget", "0.05",
         "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache")],
        capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    with open(tmp_path / "out" / "anchors.csv") as f:
        rows = list(csv.DictReader(f))
    got = {(r["anchor"], r["p"], r["d"]) for r in rows}
    for d in ("4", "9"):
        assert {("hulltree", "1", d), ("hulltree-tracked", "2", d), ("ckdtree", "1", d),
                ("pykdtree", "2", d), ("pynanoflann", "1", d), ("pynanoflann", "2", d)} <= got
    assert ("pykdtree", "1", "4") not in got  # pykdtree has no L1
    assert all(float(r["exact"]) == 1.0 and int(r["checked"]) > 0 for r in rows)
    # The two hulltree rows of a norm share one build, reported on both.
    for p in ("1", "2"):
        cold, tracked = ([r["build_s"] for r in rows if r["anchor"] == a and r["p"] == p and r["d"] == "4"]
                         for a in ("hulltree", "hulltree-tracked"))
        assert cold == tracked
    meta = json.loads((tmp_path / "out" / "anchors.json").read_text())["meta"]
    assert meta["load_before"] and meta["load_after"]
    assert "| pynanoflann |" in (tmp_path / "out" / "anchors.md").read_text()


def test_a_missing_optional_anchor_says_what_to_install(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    from step_latency.anchors import optional

    with pytest.raises(SystemExit, match=r"needs no_such_tree_module.*ioda\[bench\]"):
        optional("no_such_tree_module.kdtree")
