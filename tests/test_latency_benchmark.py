"""The latency benchmark runs end to end at a tiny size and writes whole tables (no timing checks)."""

import csv
import subprocess
import sys
from pathlib import Path

BENCHMARK = Path(__file__).resolve().parents[1] / "benchmarks" / "latency.py"


def test_latency_benchmark_writes_its_tables(tmp_path):
    done = subprocess.run(
        [sys.executable, str(BENCHMARK), "--sizes", "1e3", "--dims", "4", "--detectors", "knn,deep_svdd",
         "--searches", "kdtree,faiss-hnsw", "--repeats", "30", "--queries", "10", "--budget", "0.05",
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    with open(tmp_path / "latency.csv") as f:
        rows = list(csv.DictReader(f))
    cells = {(r["detector"], r["search"]) for r in rows}
    assert {("knn", "kdtree"), ("deep_svdd", "faiss-hnsw"), ("reference", "numpy-brute")} <= cells
    recalls = [float(r["recall_at_1"]) for r in rows if r["recall_at_1"]]
    assert recalls and all(0.0 <= x <= 1.0 for x in recalls)
    assert "| reference |" in (tmp_path / "latency.md").read_text()
