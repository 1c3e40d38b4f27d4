"""Every detector x search at each history size |D| and state dimension d (the default mode).

For each cell this times ``IODA.imagine`` on one in-distribution state (detect only), on
one state just past the row's detector's boundary (detect + project, the whole step),
the search alone on those states, a batch of 1024 states, and recall@1 against an exact
k-d tree; and the paper's reference in the same run.
"""

from __future__ import annotations

import gc
import math
import re
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import ioda

from .data import EPISODE_LEN, push_out, rollouts
from .reference import Reference
from .report import human
from .timing import BATCH, tile, time_batch, time_calls

DEFAULT_SIZES = (1_000, 10_000)
DEFAULT_DIMS = (4, 8)
FULL_SIZES = (1_000, 10_000, 100_000, 1_000_000)
FULL_DIMS = (4, 8, 16, 32)
SEARCHES: dict[str, tuple[str, dict[str, Any]]] = {
    "brute": ("brute", {}),
    "kdtree": ("kdtree", {}),
    "hulltree": ("hulltree", {}),
    "faiss-flat": ("faiss", {"index": "flat"}),
    "faiss-hnsw": ("faiss", {"index": "hnsw"}),
}
SEARCH_EF = ioda.get_plugin("search", "faiss").default_params()["ef_search"]
DETECTORS = ("deep_svdd", "iforest", "knn", "pyod")
REFERENCE = ("reference", "numpy-brute")

COLUMNS = (
    "n", "d", "metric", "detector", "search", "fit_n", "notes",
    "id_p50_us", "id_p99_us", "ood_p50_us", "ood_p99_us", "proj_p50_us", "proj_p99_us",
    "proj_id_p50_us",
    "n_id", "n_ood", "batch", "batch_id_per_s", "batch_ood_per_s",
    "recall_at_1", "ood_gap", "speedup_ood_p50", "speedup_id_p50",
)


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

def _base(label: str) -> str:
    """``faiss-hnsw-ef256`` -> ``faiss-hnsw``; other labels unchanged."""
    return "faiss-hnsw" if _ef(label) is not None else label


def _ef(label: str) -> int | None:
    match = re.fullmatch(r"faiss-hnsw-ef(\d+)", label)
    return int(match.group(1)) if match else None

