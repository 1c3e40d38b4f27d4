"""The latency benchmark runs end to end at a tiny size and writes whole tables (no timing checks)."""

import csv
import subprocess
import sys
from pathlib import Path

BENCHMARK = Path(__file__).resolve().parents[1] / "benchmarks" / "latency.py"
TINY = ["--repeats", "20", "--queries", "10", "--budget", "0.05"]


def run(*args):
    done = subprocess.run([sys.executable, str(BENCHMARK), *args, *TINY], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_latency_benchmark_writes_its_tables(tmp_path):
    run("--sizes", "1e3", "--dims", "4", "--detectors", "knn,deep_svdd",
        "--searches", "kdtree,hulltree,faiss-hnsw", "--out", str(tmp_path))
    cells = {(r["detector"], r["search"]) for r in rows(tmp_path / "latency.csv")}
    assert {("knn", "kdtree"), ("knn", "hulltree"), ("deep_svdd", "faiss-hnsw"),
            ("reference", "numpy-brute")} <= cells
    recalls = [float(r["recall_at_1"]) for r in rows(tmp_path / "latency.csv") if r["recall_at_1"]]
    assert recalls and all(0.0 <= x <= 1.0 for x in recalls)
    assert "| reference |" in (tmp_path / "latency.md").read_text()


def test_targets_mode_sets_targets_beside_results_and_writes_the_docs_page(tmp_path):
    docs = tmp_path / "performance.md"
    docs.write_text("# Performance\n\nintro\n\n<!-- latency-targets:begin -->\nold\n"
                    "<!-- latency-targets:end -->\n\noutro\n")
    out = run("--targets", "--sizes", "2e3", "--dims", "4,9", "--walk-count", "3",
              "--walk-steps", "6", "--detector-size", "2000", "--out", str(tmp_path / "out"),
              "--cache", str(tmp_path / "cache"), "--docs", str(docs))
    walks = rows(tmp_path / "out" / "walks.csv")
    assert {r["history"] for r in walks} == {"smooth", "random-walk"}
    assert {(r["search"], r["track"]) for r in walks} >= {("hulltree", "True"), ("hulltree", "False"),
                                                          ("kdtree", "False")}
    exact = [float(r["recall_at_1"]) for r in walks if r["search"] in ("hulltree", "kdtree")]
    assert exact == [1.0] * len(exact)  # exact searches agree with the k-d tree on every step
    assert {r["detector"] for r in rows(tmp_path / "out" / "detectors.csv")} == \
        {"deep_svdd", "iforest", "pyod"}
    text = docs.read_text()
    assert text.startswith("# Performance\n\nintro") and text.rstrip().endswith("outro")
    assert "old" not in text and "| target | measured | verdict |" in text
    assert "p99 <= 1 ms" in out and ("met" in out or "missed" in out)
    assert list((tmp_path / "cache").glob("deep_svdd-*.npz"))  # a rerun loads the detectors
