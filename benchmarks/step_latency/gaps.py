"""Each search's projection alone at set distances from D (``--gaps``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import ioda

from .data import at_gap, rollouts
from .grid import SEARCH_EF, _base, _ef, _fit_searches, _recall
from .report import fmt, human
from .timing import time_calls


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

