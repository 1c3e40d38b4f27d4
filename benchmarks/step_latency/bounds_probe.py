"""Why hulltree's exact p99 misses at d = 32: how many nodes and leaves a cold query opens.

The walks of ``benchmarks/latency.py --targets`` (a random-walk or smooth history, the
same seed, the same Deep SVDD boundary, L1), searched best first as
[hull_kernels][ioda.plugins.searches.hull_kernels] does, counting for each query the
best-first queue's peak, the nodes popped and the leaves scanned. Counts do not depend on
the machine's load; the kernel times printed beside them do.

    python benchmarks/step_latency/bounds_probe.py --n 1e6 --dim 32
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numba as nb
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/, for step_latency

import ioda  # noqa: E402
from ioda.plugins.searches import hull_kernels as kernels  # noqa: E402
from step_latency.data import history_states, walks_out  # noqa: E402
from step_latency.walks import deep_svdd  # noqa: E402

QUEUE = 1 << 20  # larger than any peak: the probe counts, it never falls back


@nb.njit(cache=False)
def counts(q, points, ids, kids, starts, stops, lo, hi, support, edges, inv_sqrt, radius, scale):
    """``(queue peak, nodes popped, leaves scanned)`` of one cold k = 1 best-first query."""
    best_d, best_i = np.empty(1), np.empty(1, np.int64)
    heap_lb, heap_v = np.empty(QUEUE), np.empty(QUEUE, np.int64)
    margin = kernels._start(q, 1, np.empty(0, np.int64), points, ids, 1, scale, best_d, best_i)
    size = kernels._push(heap_lb, heap_v, 0, 0.0, 0)
    peak, pops, leaves = 1, 0, 0
    while size > 0:
        if heap_lb[0] > best_d[0] + margin:
            break
        v = heap_v[0]
        size = kernels._pop(heap_lb, heap_v, size)
        pops += 1
        child = kids[v]
        if child < 0:
            kernels._scan_leaf(v, q, 1, points, ids, starts, stops, 1, best_d, best_i)
            leaves += 1
            continue
        for c in (child, child + 1):
            bound = kernels._bound(c, q, lo, hi, support, edges, inv_sqrt, 1, radius)
            if bound <= best_d[0] + margin:
                size = kernels._push(heap_lb, heap_v, size, bound, c)
                peak = max(peak, size)
    return peak, pops, leaves


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point: prints percentiles of the counts and of the kernel's time."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=float, default=1e6, help="|D|")
    parser.add_argument("--dim", type=int, default=32)
    parser.add_argument("--history", default="random-walk", choices=("random-walk", "smooth"))
    parser.add_argument("--cache", default="outputs/latency/cache", help="Deep SVDD fits, as --targets")
    args = parser.parse_args(argv)
    n, d = int(args.n), args.dim
    from threadpoolctl import threadpool_limits

    states, ids = history_states(args.history, n, d, 0)
    D = ioda.History(states, ids).states
    detector, _ = deep_svdd(D, args.history, SimpleNamespace(seed=0, fit_max=100_000, cache=args.cache))
    walks = walks_out(D, detector._score, detector.threshold_, 50, 40, np.random.default_rng([0, n, d, 11]))
    queries = walks.reshape(-1, d)
    with threadpool_limits(1):
        s = ioda.create("search", "hulltree").fit(D, ioda.create("metric", "l1").fit(D))
        found = np.array([counts(q, s.points_, s.ids_, s.kids_, s.starts_, s.stops_, s.lo_, s.hi_,
                                 s.support_, s.edges_, s.inv_sqrt_, s.radius_, s.scale_)
                          for q in queries])
        times = []
        for q in queries:
            t0 = time.perf_counter_ns()
            s._search(q[None], 1, np.empty(0, np.int64))
            times.append((time.perf_counter_ns() - t0) / 1e3)
    load = Path("/proc/loadavg").read_text().strip()
    print(f"|D| = {n}, d = {d}, {args.history}, {len(queries)} queries; load {load}")
    for i, name in enumerate(("queue peak", "nodes popped", "leaves scanned")):
        print(f"{name}: p50/p90/p99/max", np.percentile(found[:, i], [50, 90, 99, 100]))
    print("cold kernel us p50/p90/p99/max", np.percentile(times, [50, 90, 99, 100]).round())


if __name__ == "__main__":
    main()
