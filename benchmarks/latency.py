"""Latency of one IODA control step (detect + project), beside the paper's reference algorithm.

For every detector x search, history size |D| and state dimension d, this times

* ``id``: ``IODA.imagine`` on one in-distribution state (detect only: the projection does
  not run),
* ``ood``: ``IODA.imagine`` on one out-of-distribution state (detect + project: the whole
  step),
* ``proj``: the search's projection alone (``search._query(x, 1)``) on the same OOD states,
  and ``proj(id)`` on the in-distribution states (how much the distance to D costs),
* ``batch``: ``IODA.imagine`` on a batch of 1024 states (in- and out-of-distribution),
  reported as states per second,
* ``recall@1`` of the projection on the OOD states against an exact k-d tree,

and, in the same run so the ratio survives a noisy machine, the paper's reference
algorithm: a torch ``nn.Sequential`` Deep SVDD forward pass on a ``(1, d)`` tensor per
state, plus ``np.abs(D - s).sum(1).argmin()`` when the state is OOD.

Data: D is many episodes of goal-directed rollouts (a handful of task families, each
episode drifting from a perturbed start to a perturbed goal, plus a mixture of sinusoids
and a smoothed random walk). In-distribution queries are states of *fresh* episodes of
the same tasks that the detector accepts. OOD queries start at states of D and are pushed
along a ray (outward from D's mean, with noise) until the row's detector first flags
them, i.e. just past its threshold. How far that is depends on the detector: the knn
detector flags states that have just left the familiar trajectories; Deep SVDD and
isolation forest flag states beyond the envelope of D, which are many inter-state
spacings away from D and so cost an exact search more. The ``ood_gap`` column gives the
median distance of a row's OOD states to D in units of D's median nearest-neighbour
spacing.

Everything is timed on one thread (torch, faiss, and BLAS/OpenMP through threadpoolctl);
pin the process to a core for steadier numbers::

    taskset -c 0 python benchmarks/latency.py            # modest grid, ~1-2 minutes
    taskset -c 0 python benchmarks/latency.py --full     # |D| up to 1e6, d up to 32

Times are p50/p99 of ``time.perf_counter_ns`` around single calls after a warm-up, with
the garbage collector left on (as in a control loop; the setup's objects are frozen out of
its scans). Slow cells stop early after
``--budget`` seconds (with at least 20 calls); ``n`` in the CSV says how many calls each
percentile rests on, and ``batch`` how many states a batch held when a full batch of 1024
would not fit the budget.
"""

from __future__ import annotations

import argparse
import csv
import gc
import io
import math
import os
import platform
import re
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import faiss
import numpy as np
import torch
from scipy.signal import lfilter
from threadpoolctl import threadpool_limits
from torch import nn
from tqdm.auto import tqdm

import ioda

DEFAULT_SIZES = (1_000, 10_000)
DEFAULT_DIMS = (4, 8)
FULL_SIZES = (1_000, 10_000, 100_000, 1_000_000)
FULL_DIMS = (4, 8, 16, 32)
SEARCHES: dict[str, tuple[str, dict[str, Any]]] = {
    "brute": ("brute", {}),
    "kdtree": ("kdtree", {}),
    "faiss-flat": ("faiss", {"index": "flat"}),
    "faiss-hnsw": ("faiss", {"index": "hnsw"}),
}
SEARCH_EF = ioda.get_plugin("search", "faiss").default_params()["ef_search"]
DETECTORS = ("deep_svdd", "iforest", "knn", "pyod")
REFERENCE = ("reference", "numpy-brute")
EPISODE_LEN = 500
N_TASKS = 8
MIN_CALLS = 20
BATCH = 1024

COLUMNS = (
    "n", "d", "metric", "detector", "search", "fit_n", "notes",
    "id_p50_us", "id_p99_us", "ood_p50_us", "ood_p99_us", "proj_p50_us", "proj_p99_us",
    "proj_id_p50_us",
    "n_id", "n_ood", "batch", "batch_id_per_s", "batch_ood_per_s",
    "recall_at_1", "ood_gap", "speedup_ood_p50", "speedup_id_p50",
)


# --------------------------------------------------------------------------- data


def rollouts(n: int, d: int, seed: int, stream: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` states of goal-directed episodes, and each state's episode id.

    The task families (start and goal of each) depend on ``seed`` only; the episodes on
    ``seed`` and ``stream``, so ``stream=1`` gives fresh rollouts of the same tasks.
    """
    tasks = np.random.default_rng([seed, 0])
    starts = tasks.uniform(-1, 1, (N_TASKS, d))
    goals = tasks.uniform(-1, 1, (N_TASKS, d))
    rng = np.random.default_rng([seed, 1 + stream])
    n_ep = -(-n // EPISODE_LEN)
    t = np.arange(EPISODE_LEN, dtype=np.float64)[None, :, None]
    task = rng.integers(0, N_TASKS, n_ep)
    start = (starts[task] + rng.normal(scale=0.1, size=(n_ep, d)))[:, None]
    goal = (goals[task] + rng.normal(scale=0.1, size=(n_ep, d)))[:, None]
    rate = rng.uniform(0.005, 0.02, (n_ep, 1, 1))
    S = goal + (start - goal) * np.exp(-rate * t)
    for k in range(1, 4):
        amp = rng.normal(scale=0.1 / k, size=(n_ep, 1, d))
        freq = k * rng.uniform(0.002, 0.01, (n_ep, 1, d))
        S += amp * np.sin(2 * np.pi * freq * t + rng.uniform(0, 2 * np.pi, (n_ep, 1, d)))
    noise = rng.normal(scale=0.005, size=(n_ep, EPISODE_LEN, d))
    S += np.cumsum(lfilter([0.1], [1.0, -0.9], noise, axis=1), axis=1)
    ids = np.repeat(np.arange(n_ep), EPISODE_LEN)
    return S.reshape(-1, d)[:n], ids[:n]


def push_out(D: np.ndarray, scorer: Callable[[np.ndarray], np.ndarray], threshold: float,
             count: int, rng: np.random.Generator) -> np.ndarray:
    """States of D pushed along a ray until ``scorer`` first exceeds ``threshold``.

    The ray leaves a random state of D outward from D's mean (with noise), in units of
    D's per-axis spread; its length grows geometrically (12% steps), so each returned
    state lies just past the detector's boundary. Rays that never cross are dropped.
    """
    mu, sd = D.mean(0), D.std(0) + 1e-12
    S = D[rng.integers(0, len(D), 2 * count)]
    U = (S - mu) / sd
    U /= np.linalg.norm(U, axis=1, keepdims=True) + 1e-12
    U += 0.5 * rng.normal(size=U.shape) / math.sqrt(D.shape[1])
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    Q = np.full_like(S, np.nan)
    todo = np.ones(len(S), dtype=bool)
    for r in np.geomspace(0.005, 10.0, 66) * math.sqrt(D.shape[1]):
        if not todo.any():
            break
        cand = S[todo] + r * U[todo] * sd
        hit = scorer(cand) > threshold
        rows = np.flatnonzero(todo)[hit]
        Q[rows] = cand[hit]
        todo[rows] = False
    return Q[~todo][:count]


# ------------------------------------------------------------------------- timing


def time_calls(fn: Callable[[np.ndarray], Any], queries: list[np.ndarray], repeats: int,
               budget_s: float) -> tuple[float, float, int]:
    """p50 and p99 in microseconds of ``fn(q)`` over ``queries`` (cycled), and the count."""
    if not queries:
        return math.nan, math.nan, 0
    start = time.perf_counter()
    for i in range(min(50, repeats)):  # warm-up
        fn(queries[i % len(queries)])
        if time.perf_counter() - start > budget_s / 4 and i >= 2:
            break
    ns = []
    start = time.perf_counter()
    clock = time.perf_counter_ns
    for i in range(repeats):
        q = queries[i % len(queries)]
        t0 = clock()
        fn(q)
        ns.append(clock() - t0)
        if i + 1 >= MIN_CALLS and time.perf_counter() - start > budget_s:
            break
    us = np.asarray(ns, dtype=np.float64) / 1e3
    return float(np.percentile(us, 50)), float(np.percentile(us, 99)), len(us)


def time_batch(fn: Callable[[np.ndarray], Any], X: np.ndarray, per_state_us: float,
               budget_s: float) -> tuple[float, int]:
    """States per second of ``fn`` on a batch of ``X`` (cut to fit the budget), and its size."""
    if len(X) == 0:
        return math.nan, 0
    t0 = time.perf_counter()
    fn(X[:8])  # warm-up, and a first guess of the cost per state
    per_state = min(per_state_us * 1e-6, (time.perf_counter() - t0) / 8)
    fits = int(budget_s / 3 / max(per_state, 1e-9))
    X = X[: max(8, min(len(X), fits))]
    fn(X)
    times = []
    start = time.perf_counter()
    while len(times) < 30 and (len(times) < 3 or time.perf_counter() - start < budget_s):
        t0 = time.perf_counter_ns()
        fn(X)
        times.append(time.perf_counter_ns() - t0)
    return len(X) / (float(np.median(times)) / 1e9), len(X)


def tile(X: np.ndarray, size: int) -> np.ndarray:
    """``X`` repeated to ``size`` rows."""
    if len(X) == 0:
        return X
    return X[np.arange(size) % len(X)]


# ---------------------------------------------------------------------- reference


class Reference:
    """The paper's per-step algorithm: a torch Deep SVDD forward, then an L1 argmin over D.

    The torch network carries the weights of the fitted ioda Deep SVDD, so both flag the
    same states (up to float32 rounding).
    """

    def __init__(self, det, D: np.ndarray):
        layers: list[nn.Module] = []
        for i, W in enumerate(det.weights_):
            lin = nn.Linear(W.shape[0], W.shape[1], bias=False)
            lin.weight.data = torch.as_tensor(W.T.copy(), dtype=torch.float32)
            layers.append(lin)
            if i < len(det.weights_) - 1:
                layers.append(nn.LeakyReLU(0.1))
        self.net = nn.Sequential(*layers).eval()
        self.center = torch.as_tensor(det.center_, dtype=torch.float32)
        self.mean, self.scale, self.threshold = det.mean_, det.scale_, det.threshold_
        self.D = D

    def score(self, s: np.ndarray) -> float:
        x = torch.as_tensor((s - self.mean) / self.scale, dtype=torch.float32).reshape(1, -1)
        with torch.no_grad():
            return float(((self.net(x) - self.center) ** 2).sum())

    def step(self, s: np.ndarray) -> np.ndarray:
        if self.score(s) > self.threshold:
            return self.D[np.abs(self.D - s).sum(1).argmin()]
        return s

    def project(self, s: np.ndarray) -> np.ndarray:
        """The OOD branch, taken unconditionally (the forward pass, then the argmin)."""
        self.score(s)
        return self.D[np.abs(self.D - s).sum(1).argmin()]


# --------------------------------------------------------------------------- grid


def fmt(x: float, digits: int = 1) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and abs(x) >= 1e4:
        return f"{x:.3g}"
    return f"{x:.{digits}f}"


def human(n: int) -> str:
    for unit, div in (("M", 1_000_000), ("k", 1_000)):
        if n >= div and n % div == 0:
            return f"{n // div}{unit}"
    return str(n)


def fit_detectors(names: list[str], D: np.ndarray, args, rng: np.random.Generator,
                  seed: int) -> dict[str, tuple[Any, int]]:
    """The non-knn detectors, each fitted once (on a subsample when D is large)."""
    out = {}
    for name in names:
        if name == "knn":
            continue
        cap = args.pyod_fit_max if name == "pyod" else args.fit_max
        X = D if len(D) <= cap else D[np.sort(rng.choice(len(D), cap, replace=False))]
        params: dict[str, Any] = {}
        if name in ("deep_svdd", "iforest"):
            params["seed"] = seed
        out[name] = (ioda.create("detector", name, **params).fit(X), len(X))
    return out


def run_cell(n: int, d: int, args, bar) -> list[dict[str, Any]]:
    seed = args.seed * 1_000_003 + n * 101 + d
    rng = np.random.default_rng(seed)
    states, ids = rollouts(n, d, args.seed)
    history = ioda.History(states, ids)
    D = history.states
    metric = ioda.create("metric", args.metric).fit(D)
    oracle = ioda.create("search", "kdtree").fit(D, metric)
    gap_unit = float(np.median(oracle.query(D[rng.integers(0, n, 2000)], 2)[0][:, 1]))
    # In-distribution candidates: fresh rollouts first, then states of D jittered by a
    # tenth of the spacing (a small D covers too little for fresh rollouts to be familiar).
    fresh, _ = rollouts(max(4 * args.queries, 4 * EPISODE_LEN), d, args.seed, stream=1)
    jitter = D[rng.integers(0, n, 2 * args.queries)]
    jitter = jitter + rng.normal(scale=0.1 * gap_unit / d, size=jitter.shape)
    id_pool = np.concatenate([fresh[rng.choice(len(fresh), 2 * args.queries, replace=False)],
                              jitter])

    fitted = fit_detectors(args.detectors, D, args, rng, args.seed)
    searches = _fit_searches(args.searches, D, metric, args)

    # OOD queries per detector, pushed just past its boundary (knn: exact distances).
    ood_pool: dict[str, np.ndarray] = {}
    knn_oracle = None
    for name in args.detectors:
        if name == "knn":
            knn_oracle = ioda.create("detector", "knn", seed=args.seed)
            knn_oracle.fit_with_search(D, oracle)
            scorer, thr = knn_oracle._score, knn_oracle.threshold_
        else:
            scorer, thr = fitted[name][0]._score, fitted[name][0].threshold_
        ood_pool[name] = push_out(D, scorer, thr, args.queries, rng)

    # Collect once, then freeze what survives: later collections (left on, as in a control
    # loop) then scan only the objects the timed calls create, not the whole setup.
    gc.collect()
    gc.freeze()
    rows: list[dict[str, Any]] = []
    ref_ood_p50 = ref_id_p50 = math.nan
    if "deep_svdd" in fitted:
        ref = Reference(fitted["deep_svdd"][0], D)
        Q = [q for q in ood_pool["deep_svdd"]]
        qi = [q for q in id_pool if ref.score(q) <= ref.threshold][: args.queries]
        with threadpool_limits(limits=1):
            ip50, ip99, nid = time_calls(ref.step, qi, args.repeats, args.budget)
            op50, op99, nood = time_calls(ref.project, Q, args.repeats, args.budget)
            bid, _ = time_batch(lambda X: [ref.step(s) for s in X], tile(np.array(qi), BATCH),
                                ip50, args.budget)
            bood, bsize = time_batch(lambda X: [ref.project(s) for s in X],
                                     tile(ood_pool["deep_svdd"], BATCH), op50, args.budget)
        ref_ood_p50, ref_id_p50 = op50, ip50
        # The reference and ioda must agree on the projection (distance, for ties).
        got = np.array([np.abs(ref.project(q) - q).sum() for q in Q[:20]])
        want = np.abs(D[oracle.query(np.array(Q[:20]), 1)[1][:, 0]] - np.array(Q[:20])).sum(1)
        agree = bool(np.allclose(got, want)) if args.metric == "l1" else None
        rows.append(dict(
            n=n, d=d, metric="l1", detector=REFERENCE[0], search=REFERENCE[1],
            fit_n=fitted["deep_svdd"][1],
            notes="torch forward per state + L1 argmin"
            + ("" if agree in (True, None) else "; DISAGREES with ioda"),
            id_p50_us=ip50, id_p99_us=ip99, ood_p50_us=op50, ood_p99_us=op99,
            proj_p50_us=math.nan, proj_p99_us=math.nan, proj_id_p50_us=math.nan, n_id=nid,
            n_ood=nood, batch=bsize,
            batch_id_per_s=bid, batch_ood_per_s=bood, recall_at_1=1.0,
            ood_gap=_gap(oracle, Q, gap_unit), speedup_ood_p50=1.0, speedup_id_p50=1.0,
        ))
    bar.update(1)

    for det_name in args.detectors:
        for label in args.searches:
            search = searches[_base(label)]
            ef = _ef(label)
            if ef is not None:  # efSearch is a query-time knob: reuse the built graph
                search.ef_search = search.index_.hnsw.efSearch = ef
            notes = []
            if det_name == "knn":
                slow = label in ("brute", "faiss-flat") and n * d > 2e5
                # Calibrating on 10k states costs 10k slow queries; an exact search finds
                # the same distances as the k-d tree, so take the k-d tree's threshold.
                det = ioda.create("detector", "knn", seed=args.seed,
                                  calibration_size=50 if slow else 10_000)
                det.fit_with_search(D, search)
                if slow:
                    det.threshold_ = knn_oracle.threshold_
                    notes.append("threshold of the kdtree knn (same exact distances)")
                fit_n = n
            else:
                det, fit_n = fitted[det_name]
                if fit_n < n:
                    notes.append(f"fit on {human(fit_n)} of {human(n)}")
            step = ioda.IODA(det, search, history)
            pool, cand = ood_pool[det_name], id_pool
            if det_name == "knn" and label in ("brute", "faiss-flat"):
                # Flagging the candidates takes one slow query each: use fewer.
                cap = max(40, min(args.queries, int(2e9 / (n * d))))
                pool, cand = pool[:cap], np.concatenate([id_pool[:cap], id_pool[-cap:]])
            with threadpool_limits(limits=1):
                Q = pool[det._score(pool) > det.threshold_] if len(pool) else pool
                QI = cand[det._score(cand) <= det.threshold_][: args.queries]
                if len(QI) < args.queries // 2:
                    notes.append(f"only {len(QI)} in-distribution states found")
                q1, qi1 = list(Q), list(QI)
                ip50, ip99, nid = time_calls(step.imagine, qi1, args.repeats, args.budget)
                op50, op99, nood = time_calls(step.imagine, q1, args.repeats, args.budget)
                pp50, pp99, _ = time_calls(lambda x, s=search: s._query(x[None], 1),
                                           q1, args.repeats, args.budget)
                pi50, _, _ = time_calls(lambda x, s=search: s._query(x[None], 1),
                                        qi1, args.repeats, args.budget / 2)
                bid, _ = time_batch(step.imagine, tile(QI, BATCH), ip50, args.budget)
                bood, bsize = time_batch(step.imagine, tile(Q, BATCH), op50, args.budget)
            if len(pool) < args.queries // 2:
                notes.append(f"only {len(pool)} OOD states found")
            if len(Q) < len(pool):
                notes.append(f"{len(Q)}/{len(pool)} pushed states flagged")
            if _base(label) == "faiss-hnsw":
                notes.append(f"M={search.m}, efSearch={search.ef_search}")
            if bsize and bsize < BATCH:
                notes.append(f"batch cut to {bsize}")
            rows.append(dict(
                n=n, d=d, metric=args.metric, detector=det_name, search=label, fit_n=fit_n,
                notes="; ".join(notes), id_p50_us=ip50, id_p99_us=ip99, ood_p50_us=op50,
                ood_p99_us=op99, proj_p50_us=pp50, proj_p99_us=pp99, proj_id_p50_us=pi50,
                n_id=nid, n_ood=nood,
                batch=bsize, batch_id_per_s=bid, batch_ood_per_s=bood,
                recall_at_1=_recall(search, oracle, Q), ood_gap=_gap(oracle, q1, gap_unit),
                speedup_ood_p50=ref_ood_p50 / op50 if op50 else math.nan,
                speedup_id_p50=ref_id_p50 / ip50 if ip50 else math.nan,
            ))
            if ef is not None:
                search.ef_search = search.index_.hnsw.efSearch = SEARCH_EF
            bar.update(1)
    gc.unfreeze()
    return rows


def _fit_searches(labels: list[str], D: np.ndarray, metric, args) -> dict[str, Any]:
    """One fitted search per base label (``faiss-hnsw-efN`` rows share ``faiss-hnsw``)."""
    searches: dict[str, Any] = {}
    for label in dict.fromkeys(_base(x) for x in labels):
        name, params = SEARCHES[label]
        params = dict(params)
        if name == "faiss":
            params["threads"] = args.build_threads
            params["seed"] = args.seed
        s = ioda.create("search", name, **params).fit(D, metric)
        if name == "faiss":
            s.threads = 1  # built on build_threads; queried (single and batch) on one
        searches[label] = s
    return searches


def _recall(search, oracle, Q: np.ndarray) -> float:
    """recall@1: the share of queries whose returned neighbour is at the exact distance."""
    if len(Q) == 0:
        return math.nan
    got, _ = search._query(Q, 1)
    want, _ = oracle._query(Q, 1)
    return float(np.mean(np.isclose(got[:, 0], want[:, 0], rtol=1e-5, atol=1e-7)))


def _gap(oracle, Q, unit: float) -> float:
    if len(Q) == 0:
        return math.nan
    return float(np.median(oracle._query(np.asarray(Q), 1)[0][:, 0]) / max(unit, 1e-300))


# ---------------------------------------------------------------------- gap sweep


def at_gap(D: np.ndarray, oracle, unit: float, gap: float, count: int,
           rng: np.random.Generator) -> np.ndarray:
    """States of D pushed along rays (as in :func:`push_out`) to ``gap`` spacings from D.

    Bisection on each ray's length against the exact distance; states that end more than
    10% off the target are dropped.
    """
    mu, sd = D.mean(0), D.std(0) + 1e-12
    S = D[rng.integers(0, len(D), 2 * count)]
    U = (S - mu) / sd
    U /= np.linalg.norm(U, axis=1, keepdims=True) + 1e-12
    U += 0.5 * rng.normal(size=U.shape) / math.sqrt(D.shape[1])
    U = U / np.linalg.norm(U, axis=1, keepdims=True) * sd
    target = gap * unit

    def dist(r: np.ndarray) -> np.ndarray:
        return oracle._query(S + r[:, None] * U, 1)[0][:, 0]

    lo, hi = np.zeros(len(S)), np.full(len(S), target / np.abs(U).sum(1))
    for _ in range(12):  # bracket: grow hi until it is far enough
        short = dist(hi) < target
        if not short.any():
            break
        hi[short] *= 2
    for _ in range(20):
        mid = (lo + hi) / 2
        below = dist(mid) < target
        lo[below], hi[~below] = mid[below], mid[~below]
    Q = S + hi[:, None] * U
    ok = np.abs(dist(hi) / target - 1) < 0.1
    return Q[ok][:count]


def run_gaps(n: int, d: int, args, bar) -> list[dict[str, Any]]:
    """Projection alone (``search._query``) at set distances from D, for every search."""
    rng = np.random.default_rng([args.seed, n, d, 7])
    states, _ = rollouts(n, d, args.seed)
    D = ioda.History(states).states
    metric = ioda.create("metric", args.metric).fit(D)
    oracle = ioda.create("search", "kdtree").fit(D, metric)
    unit = float(np.median(oracle.query(D[rng.integers(0, n, 2000)], 2)[0][:, 1]))
    searches = _fit_searches(args.searches, D, metric, args)
    rows = []
    for gap in args.gaps:
        Q = at_gap(D, oracle, unit, gap, args.queries, rng)
        for label in args.searches:
            search = searches[_base(label)]
            ef = _ef(label)
            if ef is not None:
                search.ef_search = search.index_.hnsw.efSearch = ef
            with threadpool_limits(limits=1):
                p50, p99, calls = time_calls(lambda x, s=search: s._query(x[None], 1),
                                             list(Q), args.repeats, args.budget)
            rows.append(dict(n=n, d=d, metric=args.metric, search=label, gap=gap,
                             queries=len(Q), calls=calls, proj_p50_us=p50, proj_p99_us=p99,
                             recall_at_1=_recall(search, oracle, Q)))
            if ef is not None:
                search.ef_search = search.index_.hnsw.efSearch = SEARCH_EF
            bar.update(1)
    return rows


def gaps_markdown(rows: list[dict[str, Any]]) -> str:
    out = []
    for n, d in dict.fromkeys((r["n"], r["d"]) for r in rows):
        cell = [r for r in rows if (r["n"], r["d"]) == (n, d)]
        gaps = list(dict.fromkeys(r["gap"] for r in cell))
        out += [f"\n\\|D\\| = {human(n)}, d = {d}: projection p50 / p99 in us (recall@1) at a "
                "distance to D of `gap` median nearest-neighbour spacings\n",
                "| search | " + " | ".join(f"gap {g:g}" for g in gaps) + " |",
                "|---|" + "---|" * len(gaps)]
        for label in dict.fromkeys(r["search"] for r in cell):
            by_gap = {r["gap"]: r for r in cell if r["search"] == label}
            out.append(f"| {label} | " + " | ".join(
                f"{fmt(by_gap[g]['proj_p50_us'])} / {fmt(by_gap[g]['proj_p99_us'])} "
                f"({fmt(by_gap[g]['recall_at_1'], 3)})" for g in gaps) + " |")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------------- output


def markdown(rows: list[dict[str, Any]]) -> str:
    names = ["\\|D\\|", "d", "detector", "search", "id p50", "id p99", "ood p50", "ood p99",
             "proj p50", "proj(id) p50", "batch id /s", "batch ood /s", "recall@1", "ood gap",
             "speedup", "notes"]
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    for r in rows:
        lines.append("| " + " | ".join([
            human(r["n"]), str(r["d"]), r["detector"], r["search"],
            fmt(r["id_p50_us"]), fmt(r["id_p99_us"]), fmt(r["ood_p50_us"]),
            fmt(r["ood_p99_us"]), fmt(r["proj_p50_us"]), fmt(r["proj_id_p50_us"]),
            fmt(r["batch_id_per_s"], 0),
            fmt(r["batch_ood_per_s"], 0), fmt(r["recall_at_1"], 3), fmt(r["ood_gap"], 1),
            fmt(r["speedup_ood_p50"], 0) + "x", r["notes"] or "",
        ]) + " |")
    return "\n".join(lines) + "\n"


def write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def preamble(args, wall_s: float) -> str:
    try:
        affinity = sorted(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        affinity = []
    return "\n".join([
        "# IODA step latency",
        "",
        f"Command: `{' '.join(['python', *sys.argv])}`  ",
        f"Wall time: {wall_s:.0f} s; {time.strftime('%Y-%m-%d %H:%M:%S')}; "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"pinned to {affinity}; Python {platform.python_version()}, numpy {np.__version__}, "
        f"torch {torch.__version__}, faiss {faiss.__version__}; metric {args.metric}; "
        f"seed {args.seed}; load average at the end {_load()}.",
        "",
        "Times in microseconds, one thread, p50/p99 over single calls of `IODA.imagine` on "
        "a `(d,)` state: `id` = an in-distribution state (detect only), `ood` = a state just "
        "past the row's detector's boundary (detect + project, the whole step), `proj` = "
        "the search alone on those states (`proj(id)`: on the in-distribution ones). "
        "`batch` = states/s of `imagine` on 1024 states. "
        "`ood gap` = median distance of the OOD states to D over D's median nearest-"
        "neighbour spacing. `speedup` = reference ood p50 / row ood p50 (the reference: "
        "torch Deep SVDD forward on a (1, d) tensor + `np.abs(D - s).sum(1).argmin()`, "
        "timed in the same run). Detectors other than knn are fitted once per (|D|, d), on "
        f"at most {human(args.fit_max)} states ({human(args.pyod_fit_max)} for pyod: some PyOD "
        "models, ECOD for one, rescan their training set on every call).",
        "",
        "",
    ])


def _load() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:  # not available here
        return "unknown"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--full", action="store_true",
                   help="the full grid: |D| in 1e3..1e6, d in 4..32 (tens of minutes)")
    p.add_argument("--sizes", type=_ints, help="history sizes, comma-separated (1e4 ok)")
    p.add_argument("--dims", type=_ints, help="state dimensions, comma-separated")
    p.add_argument("--detectors", type=_names, default=list(DETECTORS))
    p.add_argument("--searches", type=_names, default=list(SEARCHES),
                   help=f"any of {', '.join(SEARCHES)}; faiss-hnsw-efN: the same HNSW graph "
                        "queried with efSearch=N")
    p.add_argument("--metric", default="l1")
    p.add_argument("--repeats", type=int, default=1000, help="single-state calls per cell")
    p.add_argument("--budget", type=float,
                   help="seconds one measurement may take before it stops early "
                        "(default 0.25, 1 with --full)")
    p.add_argument("--queries", type=int, default=200, help="distinct query states per set")
    p.add_argument("--fit-max", type=int, default=100_000,
                   help="fit deep_svdd and iforest on at most this many states")
    p.add_argument("--pyod-fit-max", type=int, default=10_000,
                   help="fit pyod on at most this many states")
    p.add_argument("--build-threads", type=int, default=1,
                   help="threads to build faiss indexes (>1 makes HNSW graphs and recall "
                        "vary run to run); queries always use one")
    p.add_argument("--gaps", type=_floats,
                   help="instead of the grid, time each search's projection alone on states "
                        "at these distances from D (in median nearest-neighbour spacings); "
                        "writes latency_gaps.csv/.md")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("outputs/latency"),
                   help="where to write latency.csv/.md (the shipped full grid is in benchmarks/results)")
    args = p.parse_args(argv)
    args.sizes = args.sizes or list(FULL_SIZES if args.full else DEFAULT_SIZES)
    args.dims = args.dims or list(FULL_DIMS if args.full else DEFAULT_DIMS)
    if args.budget is None:
        args.budget = 1.0 if args.full else 0.25
    detectors, metrics = ioda.registry("detector"), ioda.registry("metric")
    bad = [x for x in args.detectors if x not in detectors or x not in DETECTORS]
    if bad:
        p.error(f"unknown detector(s) {bad}; choose from {list(DETECTORS)}")
    bad = [x for x in args.searches if _base(x) not in SEARCHES]
    if bad:
        p.error(f"unknown search(es) {bad}; choose from {list(SEARCHES)}")
    if args.metric not in metrics:
        p.error(f"unknown metric {args.metric!r}; choose from {list(metrics)}")
    if min(args.sizes) < 2 * EPISODE_LEN or min(args.dims) < 1 or args.repeats < 1:
        p.error(f"sizes must be >= {2 * EPISODE_LEN}, dims and repeats >= 1")
    return args


def _base(label: str) -> str:
    """``faiss-hnsw-ef256`` -> ``faiss-hnsw``; other labels unchanged."""
    return "faiss-hnsw" if _ef(label) is not None else label


def _ef(label: str) -> int | None:
    match = re.fullmatch(r"faiss-hnsw-ef(\d+)", label)
    return int(match.group(1)) if match else None


def _ints(text: str) -> list[int]:
    return [int(float(x)) for x in text.split(",") if x.strip()]


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x.strip()]


def _names(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(1)
    faiss.omp_set_num_threads(1)
    start = time.perf_counter()
    cells = [(n, d) for n in args.sizes for d in args.dims]
    rows: list[dict[str, Any]] = []
    if args.gaps:
        with tqdm(total=len(cells) * len(args.gaps) * len(args.searches), desc="gaps",
                  unit="row", file=sys.stderr) as bar:
            for n, d in cells:
                bar.set_postfix_str(f"|D|={human(n)} d={d}")
                rows.extend(run_gaps(n, d, args, bar))
                _write_gaps(args, rows, time.perf_counter() - start)
        text = _write_gaps(args, rows, time.perf_counter() - start)
        print(text)
        return 0
    total = len(cells) * (1 + len(args.detectors) * len(args.searches))
    with tqdm(total=total, desc="latency", unit="row", file=sys.stderr) as bar:
        for n, d in cells:
            bar.set_postfix_str(f"|D|={human(n)} d={d}")
            rows.extend(run_cell(n, d, args, bar))
            # Write what has run so far, so a long --full run leaves usable results.
            _write(args, rows, time.perf_counter() - start)
    text = _write(args, rows, time.perf_counter() - start)
    print(text)
    return 0


def _write_gaps(args, rows: list[dict[str, Any]], wall_s: float) -> str:
    table = gaps_markdown(rows)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]) if rows else [], lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    write_atomic(args.out / "latency_gaps.csv", buf.getvalue())
    head = (f"# Projection latency against distance to D\n\nCommand: "
            f"`{' '.join(['python', *sys.argv])}`  \nWall time: {wall_s:.0f} s; one thread; "
            "queries are states of D pushed along rays to the given distance.\n")
    write_atomic(args.out / "latency_gaps.md", head + table)
    return table


def _write(args, rows: list[dict[str, Any]], wall_s: float) -> str:
    table = markdown(rows)
    write_atomic(args.out / "latency.csv", to_csv(rows))
    write_atomic(args.out / "latency.md", preamble(args, wall_s) + table)
    return table


if __name__ == "__main__":
    raise SystemExit(main())
