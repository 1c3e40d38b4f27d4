"""Latency of one IODA control step (detect + project), beside the paper's reference algorithm.

Modes (one thread throughout: torch, faiss, BLAS/OpenMP through threadpoolctl; pin the
process to a core for steadier numbers):

    taskset -c 0 python benchmarks/latency.py              # grid: every detector x search, small
    taskset -c 0 python benchmarks/latency.py --full       # grid: |D| up to 1e6, d up to 32
    taskset -c 0 python benchmarks/latency.py --gaps 1,4,16  # each projection at set distances
    taskset -c 0 python benchmarks/latency.py --walks      # the step along walks out of D
    taskset -c 0 python benchmarks/latency.py --targets --docs docs/performance.md
    taskset -c 0 python benchmarks/latency.py --anchors    # hulltree beside other k-d trees

``--targets`` measures the targets at |D| = 1e6 (walks on smooth and random-walk
histories at d = 8 and 32, each detector for one state and a batch, batched
``imagine``), prints them beside the results and, with ``--docs``, writes that table
into the docs' Performance page. The parts live in ``benchmarks/step_latency/``, one
concern each. Times are p50/p99 of ``time.perf_counter_ns`` around single calls after a
warm-up, with the garbage collector left on (the setup's objects frozen out of its scans).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import faiss
import torch
from step_latency import report
from step_latency.anchors import ANCHORS, anchors_markdown, run_anchors
from step_latency.data import EPISODE_LEN, HISTORIES
from step_latency.gaps import gaps_markdown, run_gaps
from step_latency.grid import (
    COLUMNS,
    DEFAULT_DIMS,
    DEFAULT_SIZES,
    DETECTORS,
    FULL_DIMS,
    FULL_SIZES,
    SEARCHES,
    _base,
    run_cell,
)
from step_latency.targets import detectors_markdown, run_detectors, targets_markdown
from step_latency.walks import WALK_SEARCHES, run_walks, walks_markdown
from tqdm.auto import tqdm

import ioda

TARGET_SIZES = (1_000_000,)
TARGET_DIMS = (8, 32)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--gaps", type=_floats,
                      help="time each search's projection alone on states at these distances "
                           "from D (in median nearest-neighbour spacings); writes latency_gaps.*")
    mode.add_argument("--walks", action="store_true",
                      help="time the whole step along walks out of D in control-loop order; "
                           "writes walks.*")
    mode.add_argument("--targets", action="store_true",
                      help="measure the targets (walks at |D| = 1e6, d = 8 and 32, detectors, "
                           "batches) and set them beside the results; writes targets.*")
    mode.add_argument("--anchors", dest="anchors_mode", action="store_true",
                      help="time hulltree beside scipy's cKDTree, pykdtree and pynanoflann on the "
                           "walks (the search alone, L1 and L2; needs the bench extra); writes "
                           "anchors.*")
    p.add_argument("--full", action="store_true",
                   help="the full grid: |D| in 1e3..1e6, d in 4..32 (tens of minutes)")
    p.add_argument("--sizes", type=_ints, help="history sizes, comma-separated (1e4 ok)")
    p.add_argument("--dims", type=_ints, help="state dimensions, comma-separated")
    p.add_argument("--detectors", type=_names, default=list(DETECTORS))
    p.add_argument("--searches", type=_names, default=list(SEARCHES),
                   help=f"grid and gaps: any of {', '.join(SEARCHES)}; faiss-hnsw-efN: the same "
                        "HNSW graph queried with efSearch=N")
    p.add_argument("--walk-searches", type=_names, default=list(WALK_SEARCHES),
                   help="walks and targets: the searches to time along the walks")
    p.add_argument("--anchor-searches", dest="anchors", type=_names, default=list(ANCHORS),
                   help=f"anchors: any of {', '.join(ANCHORS)}")
    p.add_argument("--histories", type=_names, default=list(HISTORIES),
                   help=f"walks and targets: any of {', '.join(HISTORIES)}")
    p.add_argument("--walk-count", dest="walks_n", type=int, default=50, help="walks per history")
    p.add_argument("--walk-steps", type=int, default=40, help="states per walk")
    p.add_argument("--metric", default="l1")
    p.add_argument("--repeats", type=int, default=1000, help="single-state calls per cell")
    p.add_argument("--budget", type=float,
                   help="seconds one measurement may take before it stops early "
                        "(default 0.25, 1 with --full or --targets)")
    p.add_argument("--queries", type=int, default=200, help="distinct query states per set")
    p.add_argument("--fit-max", type=int, default=100_000,
                   help="fit deep_svdd and iforest on at most this many states")
    p.add_argument("--pyod-fit-max", type=int, default=10_000,
                   help="fit pyod on at most this many states")
    p.add_argument("--detector-size", type=int, default=100_000,
                   help="targets: the history the detectors' own costs are measured on")
    p.add_argument("--build-threads", type=int, default=1,
                   help="threads to build faiss indexes (>1 makes HNSW graphs and recall "
                        "vary run to run); queries always use one")
    p.add_argument("--cache", type=Path, default=Path("outputs/latency/cache"),
                   help="walks and targets: where fitted Deep SVDD detectors are kept between runs")
    p.add_argument("--docs", type=Path,
                   help="targets: write the targets table into this docs page (between its "
                        f"{report.DOCS_BEGIN} / {report.DOCS_END} lines)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("outputs/latency"),
                   help="where to write the tables (the shipped ones are in benchmarks/results)")
    args = p.parse_args(argv)
    args.mode = "gaps" if args.gaps else "walks" if args.walks else "targets" \
        if args.targets else "anchors" if args.anchors_mode else "grid"
    args.walks = args.walks_n
    return _defaults(p, args)


def _defaults(p: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.Namespace:
    big = args.full or args.mode in ("targets", "anchors")
    if args.mode in ("targets", "anchors"):
        args.sizes = args.sizes or list(TARGET_SIZES)
        args.dims = args.dims or list(TARGET_DIMS)
    args.sizes = args.sizes or list(FULL_SIZES if args.full else DEFAULT_SIZES)
    args.dims = args.dims or list(FULL_DIMS if args.full else DEFAULT_DIMS)
    if args.budget is None:
        args.budget = 1.0 if big else 0.25
    detectors, metrics = ioda.registry("detector"), ioda.registry("metric")
    bad = [x for x in args.detectors if x not in detectors or x not in DETECTORS]
    if bad:
        p.error(f"unknown detector(s) {bad}; choose from {list(DETECTORS)}")
    bad = [x for x in [*args.searches, *args.walk_searches] if _base(x) not in SEARCHES]
    if bad:
        p.error(f"unknown search(es) {bad}; choose from {list(SEARCHES)}")
    bad = [x for x in args.anchors if x not in ANCHORS]
    if bad:
        p.error(f"unknown anchor(s) {bad}; choose from {list(ANCHORS)}")
    bad = [x for x in args.histories if x not in HISTORIES]
    if bad:
        p.error(f"unknown history kind(s) {bad}; choose from {list(HISTORIES)}")
    if args.metric not in metrics:
        p.error(f"unknown metric {args.metric!r}; choose from {list(metrics)}")
    if min(args.sizes) < 2 * EPISODE_LEN or min(args.dims) < 1 or args.repeats < 1:
        p.error(f"sizes must be >= {2 * EPISODE_LEN}, dims and repeats >= 1")
    if args.docs is not None and args.mode != "targets":
        p.error("--docs goes with --targets")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(1)
    faiss.omp_set_num_threads(1)
    args.cache.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    cells = [(n, d) for n in args.sizes for d in args.dims]
    if args.mode == "gaps":
        text = _gaps(args, cells, start)
    elif args.mode == "anchors":
        text = _anchors(args, cells, start)
    elif args.mode in ("walks", "targets"):
        text = _walks(args, cells, start)
    else:
        text = _grid(args, cells, start)
    print(text)
    return 0


def _grid(args, cells, start) -> str:
    rows = []
    total = len(cells) * (1 + len(args.detectors) * len(args.searches))
    with tqdm(total=total, desc="latency", unit="row", file=sys.stderr) as bar:
        for n, d in cells:
            bar.set_postfix_str(f"|D|={report.human(n)} d={d}")
            rows.extend(run_cell(n, d, args, bar))
            # Write what has run so far, so a long --full run leaves usable results.
            _write_grid(args, rows, time.perf_counter() - start)
    return _write_grid(args, rows, time.perf_counter() - start)


def _write_grid(args, rows, wall_s: float) -> str:
    table = report.grid_markdown(rows)
    report.write_atomic(args.out / "latency.csv", report.to_csv(rows, COLUMNS))
    report.write_atomic(args.out / "latency.md", report.preamble(args, wall_s) + table)
    return table


def _gaps(args, cells, start) -> str:
    rows = []
    with tqdm(total=len(cells) * len(args.gaps) * len(args.searches), desc="gaps", unit="row",
              file=sys.stderr) as bar:
        for n, d in cells:
            bar.set_postfix_str(f"|D|={report.human(n)} d={d}")
            rows.extend(run_gaps(n, d, args, bar))
    table = gaps_markdown(rows)
    report.write_atomic(args.out / "latency_gaps.csv", report.to_csv(rows))
    head = (f"# Projection latency against distance to D\n\nCommand: `{report.command()}`  \n"
            f"Wall time: {time.perf_counter() - start:.0f} s; {report.machine(args)}; one thread; "
            "queries are states of D pushed along rays to the given distance.\n")
    report.write_atomic(args.out / "latency_gaps.md", head + table)
    return table


def _anchors(args, cells, start) -> str:
    rows = []
    load_before = report.load()
    total = len(cells) * len(args.histories) * sum(len(ANCHORS[a]) for a in args.anchors)
    with tqdm(total=total, desc="anchors", unit="row", file=sys.stderr) as bar:
        for n, d in cells:
            for kind in args.histories:
                bar.set_postfix_str(f"{kind} |D|={report.human(n)} d={d}")
                rows.extend(run_anchors(kind, n, d, args, bar))
                report.write_atomic(args.out / "anchors.csv", report.to_csv(rows))
    wall = time.perf_counter() - start
    meta = dict(command=report.command(), wall_s=round(wall, 1), machine=report.machine(args),
                load_before=load_before, load_after=report.load(), seed=args.seed,
                walks=args.walks_n, walk_steps=args.walk_steps)
    report.write_atomic(args.out / "anchors.json", json.dumps(dict(meta=meta, rows=rows), indent=1))
    table = anchors_markdown(rows)
    head = (f"Command: `{meta['command']}`  \nWall time: {wall:.0f} s; {meta['machine']}; load "
            f"average before {load_before}, after {meta['load_after']}.\n\n"
            "The search alone on the walk states of `--walks` (same seed), one query at a time "
            "in walk order, k = 1, one thread; times in microseconds of the library's own "
            "single-query call. `hulltree-tracked`: its tracker, seeded with the previous "
            "answer and reset at each walk's start. pykdtree serves L2 only. `exact`: share of "
            "the checked steps whose distance equals numpy brute force's.\n\n")
    report.write_atomic(args.out / "anchors.md", "# hulltree beside other exact k-d trees\n\n"
                        + head + table)
    return head + table


def _walks(args, cells, start) -> str:
    rows, det_rows = [], []
    per_cell = sum(2 if ioda.get_plugin("search", ioda_name(x)).tracks else 1
                   for x in args.walk_searches)
    total = len(cells) * len(args.histories) * per_cell + (3 if args.mode == "targets" else 0)
    with tqdm(total=total, desc=args.mode, unit="row", file=sys.stderr) as bar:
        for n, d in cells:
            for kind in args.histories:
                bar.set_postfix_str(f"{kind} |D|={report.human(n)} d={d}")
                rows.extend(run_walks(kind, n, d, args, bar))
                report.write_atomic(args.out / "walks.csv", report.to_csv(rows))
        if args.mode == "targets":
            det_rows = run_detectors(args, bar)
            report.write_atomic(args.out / "detectors.csv", report.to_csv(det_rows))
    wall = time.perf_counter() - start
    head = (f"Command: `{report.command()}`  \nWall time: {wall:.0f} s; {report.machine(args)}.\n\n"
            "Walks: each starts just past Deep SVDD's boundary and goes out to 4x as far in "
            f"{args.walk_steps} equal steps ({args.walks_n} walks per history); `IODA.imagine` is "
            "called on one step object state after state, with `reset()` at each walk's start. "
            "Times in microseconds of the whole step (detect + project). `tracked`: the "
            "search's tracker seeds each query with the previous answer (the default; `no` is "
            "`track=False`). `recall@1`: share of flagged steps whose distance equals an exact "
            "k-d tree's. `gap`: median distance to D at the first and last step, in median "
            "nearest-neighbour spacings of D. `reference`: the paper's step (torch Deep SVDD "
            "forward + `np.abs(D - s).sum(1).argmin()`) on the same states, same run. "
            "`batch /s`: states per second of `imagine` on 1024 states of which 10% are "
            "walk states (OOD) and 90% familiar.\n\n")
    walks_table = walks_markdown(rows)
    if args.mode == "walks":
        report.write_atomic(args.out / "walks.md", "# IODA step along walks out of D\n\n" + head
                            + walks_table)
        return walks_table
    table = targets_markdown(rows, det_rows)
    text = (head + "### Targets\n\n" + table + "\n### Walks\n\n" + walks_table
            + "\n### Detectors, one state and a batch of 1024 (d = 8)\n\n"
            + detectors_markdown(det_rows))
    report.write_atomic(args.out / "targets.md", "# IODA latency targets\n\n" + text)
    if args.docs is not None:
        report.write_docs(args.docs, text)
    return text


def ioda_name(label: str) -> str:
    return SEARCHES[_base(label)][0]


def _ints(text: str) -> list[int]:
    return [int(float(x)) for x in text.split(",") if x.strip()]


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x.strip()]


def _names(text: str) -> list[str]:
    return [x.strip() for x in text.split(",") if x.strip()]


if __name__ == "__main__":
    raise SystemExit(main())
