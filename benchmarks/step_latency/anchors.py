"""hulltree beside the fastest exact k-d trees, on the walks out of D (``--anchors``).

The same walk states as ``--walks`` (same seed, same Deep SVDD boundary), queried one
at a time in control-loop order with k = 1, one thread, each library called through its
own Python API: scipy's ``cKDTree`` (L1 and L2), ``pykdtree`` (L2 only: it has no other
metric) and ``pynanoflann`` (L1 and L2), against ``hulltree`` through ``Search.query``
(cold) and its tracker (seeded with the previous answer, reset at each walk's start).
Only the search is timed, not the detector; build times are reported apart. Every
answer's distance is checked against numpy brute force on a share of the steps.

pykdtree and pynanoflann are optional benchmark dependencies (the ``bench`` extra),
imported only here.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import ioda

from .data import history_states, walks_out
from .report import human
from .timing import percentiles
from .walks import deep_svdd

# name -> the norms it serves
ANCHORS: dict[str, tuple[int, ...]] = {
    "hulltree": (1, 2),
    "hulltree-tracked": (1, 2),
    "ckdtree": (1, 2),
    "pykdtree": (2,),
    "pynanoflann": (1, 2),
}
_EXTRA = "pip install 'ioda[bench]' (or: pip install pykdtree pynanoflann)"


def optional(module: str):
    """Import an optional benchmark dependency, or stop with what to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise SystemExit(f"--anchors needs {module.split('.')[0]}, which is not installed: "
                         f"{_EXTRA}") from exc


def build(name: str, E: np.ndarray, p: int, built: dict | None = None
          ) -> tuple[Callable[[np.ndarray], tuple[float, int]], Callable[[], None]]:
    """``(query, reset)`` for anchor ``name`` over embedded states ``E`` under the Lp norm ``p``.

    ``query(q)`` takes one ``(d,)`` state and returns (distance, row) of its nearest
    state; ``reset()`` starts a walk (only the tracked hulltree remembers anything).
    ``built`` keeps the fitted hulltree under key ``p``: its two rows share one build.
    """
    def none() -> None:
        return None

    if name.startswith("hulltree"):
        built = {} if built is None else built
        if p not in built:
            metric = ioda.create("metric", "l1" if p == 1 else "l2").fit(E)
            built[p] = ioda.create("search", "hulltree").fit(E, metric)
        search = built[p]
        if name == "hulltree-tracked":
            tracker = search.tracker()

            def tracked(q):
                dist, idx = tracker.query(q[None], 1)
                return float(dist[0, 0]), int(idx[0, 0])
            return tracked, tracker.reset

        def cold(q):
            dist, idx = search.query(q[None], 1)
            return float(dist[0, 0]), int(idx[0, 0])
        return cold, none
    if name == "ckdtree":
        from scipy.spatial import cKDTree

        tree = cKDTree(E, leafsize=16, balanced_tree=False, compact_nodes=False)

        def ck(q):
            dist, idx = tree.query(q, k=1, p=p)
            return float(dist), int(idx)
        return ck, none
    if name == "pykdtree":
        tree = optional("pykdtree.kdtree").KDTree(E, leafsize=16)

        def pk(q):
            dist, idx = tree.query(q[None], k=1)
            return float(dist[0]), int(idx[0])
        return pk, none
    if name == "pynanoflann":
        tree = optional("pynanoflann").KDTree(n_neighbors=1, leaf_size=16,
                                             metric="l1" if p == 1 else "l2")
        tree.fit(E)

        def nano(q):
            dist, idx = tree.kneighbors(q[None], 1)
            return float(dist[0, 0]), int(idx[0, 0])
        return nano, none
    raise ValueError(f"unknown anchor {name!r}; choose from {list(ANCHORS)}")


def brute(E: np.ndarray, Q: np.ndarray, p: int) -> np.ndarray:
    """Exact nearest distances of ``Q`` to ``E`` (numpy, one query at a time)."""
    out = np.empty(len(Q))
    for i, q in enumerate(Q):
        diff = E - q
        out[i] = np.abs(diff).sum(1).min() if p == 1 else math.sqrt(np.einsum("ij,ij->i", diff,
                                                                             diff).min())
    return out


def time_walks(query, reset, W: np.ndarray, budget_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Nanoseconds and distances of ``query`` along the walks, whole walks until ``budget_s``."""
    ns = np.full(W.shape[:2], -1, dtype=np.int64)
    dist = np.full(W.shape[:2], np.nan)
    clock = time.perf_counter_ns
    start = time.perf_counter()
    for w, walk in enumerate(W):
        if w and time.perf_counter() - start > budget_s:
            break
        reset()
        for s, q in enumerate(walk):
            t0 = clock()
            dist[w, s] = query(q)[0]
            ns[w, s] = clock() - t0
    return ns.ravel(), dist.ravel()


def run_anchors(kind: str, n: int, d: int, args, bar) -> list[dict[str, Any]]:
    """One row per anchor and norm on the walks out of a ``kind`` history of n x d states."""
    rng = np.random.default_rng([args.seed, n, d, 11])  # as run_walks: the same walks
    states, ids = history_states(kind, n, d, args.seed)
    D = ioda.History(states, ids).states
    det, _ = deep_svdd(D, kind, args)
    W = walks_out(D, det._score, det.threshold_, args.walks, args.walk_steps, rng)
    flat = W.reshape(-1, d)
    stride = 1 if n * d <= 1e6 else 13  # co-prime with 40 steps: every step of a walk checked
    rows = []
    for p in (1, 2):
        with threadpool_limits(limits=1):
            truth = brute(D, flat[::stride], p)
        built: dict = {}
        build_times: dict[str, float] = {}
        for name in args.anchors:
            if p not in ANCHORS[name]:
                continue
            shared = name.startswith("hulltree") and p in built
            t0 = time.perf_counter()
            with threadpool_limits(limits=1):
                query, reset = build(name, D, p, built)
            build_s = build_times["hulltree"] if shared else time.perf_counter() - t0
            if name.startswith("hulltree"):
                build_times["hulltree"] = build_s
            gc.collect()
            gc.freeze()
            with threadpool_limits(limits=1):
                query(flat[0])  # warm-up: compiled kernels, caches
                ns, dist = time_walks(query, reset, W, 60 * args.budget)
            gc.unfreeze()
            timed = ns >= 0
            us = ns[timed] / 1e3
            p50, p99 = percentiles(ns[timed])
            got = dist[::stride]
            ok = np.isfinite(got)
            hit = np.isclose(got[ok], truth[ok], rtol=1e-9, atol=1e-12)
            rows.append(dict(
                history=kind, n=n, d=d, p=p, anchor=name, build_s=build_s,
                steps=int(timed.sum()), of=len(timed), p50_us=p50,
                p90_us=float(np.percentile(us, 90)), p99_us=p99, max_us=float(us.max()),
                mean_us=float(us.mean()), over_1ms=int((us > 1000).sum()),
                checked=int(ok.sum()), exact=float(hit.mean()) if len(hit) else math.nan))
            del query, reset
            gc.collect()
            bar.update(1)
        del built
        gc.collect()
    return rows


def anchors_markdown(rows: list[dict[str, Any]]) -> str:
    """One line per history, d, norm and anchor: build time, p50/p90/p99/max, exactness."""
    from .report import fmt

    names = ["history", "\\|D\\|", "d", "norm", "search", "build s", "p50", "p90", "p99", "max",
             "steps > 1 ms", "exact"]
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    for r in rows:
        steps = f"{r['over_1ms']}/{r['steps']}" + (f" (of {r['of']})" if r["steps"] < r["of"] else "")
        lines.append("| " + " | ".join([
            r["history"], human(r["n"]), str(r["d"]), f"L{r['p']}", r["anchor"],
            fmt(r["build_s"]), fmt(r["p50_us"]), fmt(r["p90_us"]), fmt(r["p99_us"]),
            fmt(r["max_us"]), steps, f"{fmt(r['exact'], 3)} of {r['checked']}"]) + " |")
    return "\n".join(lines) + "\n"
