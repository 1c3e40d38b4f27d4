"""The issue's targets at |D| = 1e6, measured and set beside them (``--targets``).

Walks out of D at d = 8 on both histories and at d = 32 (see `walks`), each detector's
cost for one state and for a batch, and the batched throughput of ``imagine``; one table
says for each target whether it is met, or by what factor it is missed.
"""

from __future__ import annotations

import math
from typing import Any

from threadpoolctl import threadpool_limits

import ioda

from .data import history_states
from .report import fmt, human
from .timing import BATCH, time_batch, time_calls

# (name, detector params, per-state target in us)
# d = 32: the exact step's p99 target (issue 26: 1 ms, was 5 ms), in microseconds
EXACT_P99_US = 1000.0
DETECTOR_TARGETS = (("deep_svdd", {}, 5.0), ("iforest", {}, 50.0), ("pyod", {}, 20.0))


def library_scores(det) -> Any:
    """The detector's batch scores as the library computes them (the path ioda used before)."""
    if det.name == "iforest":
        return lambda X: -det.forest_.score_samples(det._scaled(X))
    if det.name == "pyod":
        return lambda X: det.model_.decision_function(X)
    return None  # deep_svdd: a batch runs the same numpy forward pass as before


def run_detectors(args, bar) -> list[dict[str, Any]]:
    """Per-state and batch cost of each detector's `score(X, check_input=False)` at d = 8."""
    n, d = args.detector_size, 8
    states, _ = history_states("smooth", n, d, args.seed)
    fresh, _ = history_states("smooth", 4 * BATCH, d, args.seed, stream=1)
    rows = []
    for name, params, target in DETECTOR_TARGETS:
        fit = dict(params)
        if name in ("deep_svdd", "iforest"):
            fit["seed"] = args.seed
        X = states[: min(n, args.pyod_fit_max if name == "pyod" else args.fit_max)]
        det = ioda.create("detector", name, **fit).fit(X)
        queries = [q[None] for q in fresh[:200]]
        with threadpool_limits(limits=1):
            p50, p99, calls = time_calls(lambda x, det=det: det.score(x, check_input=False), queries,
                                         args.repeats, args.budget)
            per_s, _ = time_batch(lambda B, det=det: det.score(B, check_input=False), fresh[:BATCH], p50,
                                  args.budget)
            lib = library_scores(det)
            lib_per_s = time_batch(lib, fresh[:BATCH], p50, args.budget)[0] if lib else math.nan
            lib_p50 = time_calls(lib, queries[:50], 200, args.budget / 2)[0] if lib else math.nan
        rows.append(dict(detector=name, d=d, fit_n=len(X), p50_us=p50, p99_us=p99, calls=calls,
                         target_us=target, batch_per_s=per_s, library_batch_per_s=lib_per_s,
                         library_p50_us=lib_p50))
        bar.update(1)
    return rows


def _verdict(ok: bool, factor: float | None = None) -> str:
    if ok:
        return "met"
    return "missed" + (f" ({factor:.1f}x)" if factor is not None and math.isfinite(factor) else "")


def targets_markdown(walk_rows: list[dict[str, Any]], det_rows: list[dict[str, Any]]) -> str:
    """The targets, each beside what was measured and whether it is met."""
    lines = ["| target | measured | verdict |", "|---|---|---|"]
    main = [r for r in walk_rows if r["search"] == "hulltree" and r["track"]]
    for r in main:
        where = f"{r['history']} histories, \\|D\\| = {human(r['n'])}, d = {r['d']}, hulltree tracked"
        if r["d"] <= 8:
            lines.append(f"| walks, {where}: step p50 <= 50 us | {fmt(r['p50_us'])} us | "
                         f"{_verdict(r['p50_us'] <= 50, r['p50_us'] / 50)} |")
            lines.append(f"| walks, {where}: step p99 <= 1 ms (1 kHz) | {fmt(r['p99_us'])} us "
                         f"(max {fmt(r['max_us'])} us; {r['over_1ms']} of {r['walks'] * r['steps']} "
                         f"steps > 1 ms) | {_verdict(r['p99_us'] <= 1000, r['p99_us'] / 1000)} |")
            lines.append(f"| walks, {where}: exact | recall@1 {fmt(r['recall_at_1'], 3)} against a "
                         f"k-d tree | {_verdict(r['recall_at_1'] == 1.0)} |")
            lines.append(f"| walks, {where}: >= 2000x the reference | {fmt(r['speedup_p50'], 0)}x "
                         f"(reference {fmt(r['reference_p50_us'], 0)} us) | "
                         f"{_verdict(r['speedup_p50'] >= 2000, 2000 / r['speedup_p50'])} |")
            lines.append(f"| batch of 1024, 10% OOD, {where.split(', hull')[0]}: >= 100k states/s | "
                         f"{fmt(r['batch_per_s'], 0)} /s | "
                         f"{_verdict(r['batch_per_s'] >= 1e5, 1e5 / r['batch_per_s'])} |")
        else:
            exact_ok = r["p99_us"] <= EXACT_P99_US and r["recall_at_1"] == 1.0
            approx = [a for a in walk_rows if a["d"] == r["d"] and a["history"] == r["history"]
                      and a["search"].startswith("faiss-hnsw")]
            alt = "; ".join(f"{a['search']}: p50 {fmt(a['p50_us'])} us, recall@1 "
                            f"{fmt(a['recall_at_1'], 3)}" for a in approx)
            approx_ok = any(a["p50_us"] <= 50 and a["recall_at_1"] >= 0.99 for a in approx)
            lines.append(f"| walks, {where}: exact p99 <= 1 ms, or approximate with recall@1 >= 0.99 "
                         f"at p50 <= 50 us | exact: p99 {fmt(r['p99_us'])} us (p50 "
                         f"{fmt(r['p50_us'])} us){'; ' + alt if alt else ''} | "
                         f"{_verdict(exact_ok or approx_ok, r['p99_us'] / EXACT_P99_US)} |")
    for r in det_rows:
        lines.append(f"| {r['detector']}: one state <= {r['target_us']:g} us | {fmt(r['p50_us'], 2)} us "
                     f"p50, {fmt(r['p99_us'], 2)} us p99 (library: {fmt(r['library_p50_us'])} us) | "
                     f"{_verdict(r['p50_us'] <= r['target_us'], r['p50_us'] / r['target_us'])} |")
        if math.isfinite(r["library_batch_per_s"]):
            ok = r["batch_per_s"] >= 0.9 * r["library_batch_per_s"]  # 10%: run-to-run noise
            lines.append(f"| {r['detector']}: batch scoring at least as fast as the library's "
                         "(within 10%, run-to-run noise) | "
                         f"{fmt(r['batch_per_s'], 0)} /s vs {fmt(r['library_batch_per_s'], 0)} /s | "
                         f"{_verdict(ok, r['library_batch_per_s'] / r['batch_per_s'])} |")
    return "\n".join(lines) + "\n"


def detectors_markdown(rows: list[dict[str, Any]]) -> str:
    names = ["detector", "d", "fit on", "one state p50", "p99", "target", "library one state p50",
             "batch /s", "library batch /s"]
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    for r in rows:
        lines.append("| " + " | ".join([
            r["detector"], str(r["d"]), human(r["fit_n"]), fmt(r["p50_us"], 2), fmt(r["p99_us"], 2),
            f"{r['target_us']:g}", fmt(r["library_p50_us"]), fmt(r["batch_per_s"], 0),
            fmt(r["library_batch_per_s"], 0)]) + " |")
    return "\n".join(lines) + "\n"



