"""The whole step along walks out of D, in control-loop order (``--walks``).

Each walk starts just past Deep SVDD's boundary and goes out to 4x as far in 40 equal
steps; ``IODA.imagine`` is called on one step object state after state, as the
controller calls it, with ``reset()`` at the start of each walk (an episode). Every
answer is compared with an exact k-d tree; the paper's reference is timed on the same
states in the same run, and a batch of 1024 states of which 10% are OOD gives the
throughput of ``imagine`` for vectorised envs.
"""

from __future__ import annotations

import gc
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import ioda
from ioda.plugins.detectors.deep_svdd import DeepSVDD

from .data import history_states, walks_out
from .grid import _base, _fit_searches
from .reference import Reference
from .report import human
from .timing import BATCH, percentiles, time_batch

WALK_SEARCHES = ("hulltree", "kdtree", "faiss-hnsw")
OOD_SHARE = 0.1


def deep_svdd(D: np.ndarray, kind: str, args) -> tuple[DeepSVDD, int]:
    """Deep SVDD fitted on at most ``args.fit_max`` states of D, loaded from ``args.cache`` if there."""
    n, d = D.shape
    fit_n = min(n, args.fit_max)
    path = Path(args.cache) / f"deep_svdd-{kind}-{n}-{d}-{fit_n}-seed{args.seed}.npz"
    if path.exists():
        return DeepSVDD.load(path), fit_n
    rng = np.random.default_rng([args.seed, n, d, 3])
    X = D if fit_n == n else D[np.sort(rng.choice(n, fit_n, replace=False))]
    det = ioda.create("detector", "deep_svdd", seed=args.seed).fit(X)
    det.save(path)
    return det, fit_n


def walk_step_times(step: ioda.IODA, W: np.ndarray, budget_s: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nanoseconds of each ``step.imagine`` call along the walks, the distances and flags.

    Whole walks only: after ``budget_s`` seconds the walks not begun are left out (NaN
    distance, time -1), so a slow search does not hold up the run.
    """
    ns = np.full(W.shape[:2], -1, dtype=np.int64)
    dist = np.full(W.shape[:2], np.nan)
    flagged = np.zeros(W.shape[:2], dtype=bool)
    clock = time.perf_counter_ns
    start = time.perf_counter()
    for w, walk in enumerate(W):
        if w and time.perf_counter() - start > budget_s:
            break
        step.reset()  # an episode starts
        for s, q in enumerate(walk):
            t0 = clock()
            _, ood, info = step.imagine(q)
            ns[w, s] = clock() - t0
            dist[w, s], flagged[w, s] = info["distance"][0], ood[0]
    return ns.ravel(), dist.ravel(), flagged.ravel()


def run_walks(kind: str, n: int, d: int, args, bar) -> list[dict[str, Any]]:
    """One row per search (and tracked or not) for walks out of a ``kind`` history of n x d."""
    rng = np.random.default_rng([args.seed, n, d, 11])
    states, ids = history_states(kind, n, d, args.seed)
    history = ioda.History(states, ids)
    D = history.states
    metric = ioda.create("metric", args.metric).fit(D)
    det, fit_n = deep_svdd(D, kind, args)
    W = walks_out(D, det._score, det.threshold_, args.walks, args.walk_steps, rng)
    flat = W.reshape(-1, d)
    t0 = time.perf_counter()
    searches = _fit_searches(list(dict.fromkeys(["kdtree", *args.walk_searches])), D, metric, args)
    build_s = time.perf_counter() - t0
    oracle = searches["kdtree"]
    # The k-d tree checks every step up to d = 16; beyond, it takes 0.1-1 s a far state,
    # so it checks every 13th.
    stride = 1 if d <= 16 else 13  # co-prime with 40 steps: every step of a walk gets checked
    checked = np.zeros(len(flat), dtype=bool)
    checked[::stride] = True
    truth = np.full(len(flat), np.nan)
    with threadpool_limits(limits=1):
        truth[checked] = oracle._query(flat[checked], 1)[0][:, 0]
        unit = float(np.median(oracle._query(D[rng.integers(0, n, 2000)], 2)[0][:, 1]))
    fresh, _ = history_states(kind, 4 * BATCH, d, args.seed, stream=1)
    familiar = fresh[det._score(fresh) <= det.threshold_]
    if len(familiar) < BATCH:  # a small D covers too little for fresh rollouts to be familiar
        jitter = D[rng.integers(0, n, 4 * BATCH)] + rng.normal(scale=1e-3, size=(4 * BATCH, d))
        familiar = np.concatenate([familiar, jitter[det._score(jitter) <= det.threshold_]])
    n_ood = int(round(OOD_SHARE * BATCH))
    batch = np.concatenate([flat[rng.integers(0, len(flat), n_ood)], familiar[: BATCH - n_ood]])
    batch = batch[rng.permutation(len(batch))]

    gc.collect()
    gc.freeze()
    ref = Reference(det, D)
    with threadpool_limits(limits=1):
        ref_ns = []
        start = time.perf_counter()
        for q in flat[:: max(1, len(flat) // 200)]:
            t = time.perf_counter_ns()
            ref.step(q)
            ref_ns.append(time.perf_counter_ns() - t)
            if len(ref_ns) >= 20 and time.perf_counter() - start > args.budget:
                break
    ref_p50, _ = percentiles(ref_ns)
    rows = []
    for label in args.walk_searches:
        search = searches[_base(label)]
        for track in ((True, False) if type(search).tracks else (False,)):
            step = ioda.IODA(det, search, history, metric=metric, track=track)
            with threadpool_limits(limits=1):
                step.imagine(flat[0])  # warm-up: compiled kernels, caches
                ns, dist, flagged = walk_step_times(step, W, 60 * args.budget)
                timed = ns >= 0
                ns = ns[timed]
                p50, p99 = percentiles(ns)
                per_s, size = (time_batch(step.imagine, batch, 100.0, args.budget) if p50 < 1000
                               else (math.nan, 0))  # a slow search: its batch takes minutes
            us = ns / 1e3
            mask = flagged & checked & timed
            hit = np.isclose(dist[mask], truth[mask], rtol=1e-5, atol=1e-7)  # as the grid's recall
            rows.append(dict(
                history=kind, n=n, d=d, metric=args.metric, search=label, track=track,
                walks=int(timed.sum()) // W.shape[1], steps=W.shape[1],
                flagged=float(flagged[timed].mean()),
                p50_us=p50, p90_us=float(np.percentile(us, 90)), p99_us=p99,
                max_us=float(us.max()), mean_us=float(us.mean()),
                over_1ms=int((us > 1000).sum()), recall_at_1=float(hit.mean()) if len(hit) else math.nan,
                gap_first=float(np.nanmedian(truth.reshape(W.shape[:2])[:, 0]) / unit),
                gap_last=float(np.nanmedian(truth.reshape(W.shape[:2])[:, -1]) / unit),
                reference_p50_us=ref_p50, speedup_p50=ref_p50 / p50,
                batch_per_s=per_s, batch=size, fit_n=fit_n,
                notes="; ".join(x for x in (
                    f"Deep SVDD fit on {human(fit_n)} of {human(n)}" if fit_n < n else "",
                    f"{label} built in {build_s:.0f} s (all searches)" if label == args.walk_searches[0]
                    and track else "",
                    f"M={search.m}, efSearch={search.ef_search}" if _base(label) == "faiss-hnsw" else "",
                    f"timed on {timed.sum()} of {len(timed)} steps" if not timed.all() else "",
                    f"recall on every {stride}th step" if stride > 1 else "",
                    "batch not timed (p50 over 1 ms)" if not size else "",
                ) if x),
            ))
            bar.update(1)
    gc.unfreeze()
    return rows


def walks_markdown(rows: list[dict[str, Any]]) -> str:
    """The walks as two tables narrow enough for a page (the step's latency; its exactness
    and speed against the reference), then each row's notes as a list."""
    from .report import fmt

    def table(names: list[str], cells) -> list[str]:
        lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
        for r in rows:
            key = [r["history"], human(r["n"]), str(r["d"]), r["search"],
                   "yes" if r["track"] else "no"]
            lines.append("| " + " | ".join(key + cells(r)) + " |")
        return lines

    key = ["history", "\\|D\\|", "d", "search", "tracked"]
    latency = table(key + ["flagged", "p50", "p90", "p99", "max", "steps > 1 ms"], lambda r: [
        fmt(r["flagged"], 3), fmt(r["p50_us"]), fmt(r["p90_us"]), fmt(r["p99_us"]),
        fmt(r["max_us"]), f"{r['over_1ms']}/{r['walks'] * r['steps']}"])
    quality = table(key + ["recall@1", "gap first / last", "reference p50", "speedup",
                           "batch /s"], lambda r: [
        fmt(r["recall_at_1"], 3), f"{fmt(r['gap_first'])} / {fmt(r['gap_last'])}",
        fmt(r["reference_p50_us"], 0), fmt(r["speedup_p50"], 0) + "x",
        fmt(r["batch_per_s"], 0)])
    notes = [f"- {r['history']}, |D| = {human(r['n'])}, d = {r['d']}, {r['search']}"
             f"{'' if r['track'] else ' (untracked)'}: {r['notes']}" for r in rows if r["notes"]]
    return "\n".join(latency + [""] + quality + ([""] + notes if notes else [])) + "\n"



