"""What growing D costs a control loop: `IODA.extend` on the calling thread, `imagine` during a refit.

    python benchmarks/extend_latency.py                   # |D| = 1e6, d = 8 (the targets)
    python benchmarks/extend_latency.py --n 100000 --extensions 20

Part 1: a step per search (hulltree, brute, faiss flat; detector `always`, so the detector
costs nothing) is extended 50 times by one 100-step rollout; each `extend` call is timed
on the calling thread (perf_counter) while the background rebuilds run, as they would in
use. Part 2: a hulltree step with `iforest` or `deep_svdd` (1 epoch, so its refit at 1e6
ends in minutes) answers single states along walks out of D, first with nothing in the
background, then right after an `extend` while the index rebuild and the detector refit
run in a background thread. Results go to benchmarks/results/extend_latency.json.
Timings on a shared machine are upper bounds: the load average is recorded with them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

import ioda
from ioda.core.files import atomic_write
from ioda.core.history import History
from ioda.core.synthetic import outward_walks, trajectories

OUT = Path(__file__).parent / "results" / "extend_latency.json"


def _rollouts(count: int, dim: int, seed: int) -> list[History]:
    """`count` rollouts of 100 steps, new to D (another seed)."""
    h = trajectories(100 * count, dim, steps=100, seed=seed)
    return [History(h.states[i * 100:(i + 1) * 100], next_states=h.next_states[i * 100:(i + 1) * 100])
            for i in range(count)]


def _quantiles(seconds: list[float]) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    return {"p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)),
            "max_ms": float(ms.max()), "calls": len(ms)}


def extend_costs(D: History, searches, extensions: int) -> dict:
    """p50/p99 of one `extend` call on the calling thread, per search."""
    out = {}
    for search, params in searches:
        step = ioda.build(D, "always", "l1", search, search_params=params)
        times = []
        for rollout in _rollouts(extensions, D.dim, seed=7):
            t = time.perf_counter()
            step.extend(rollout)
            times.append(time.perf_counter() - t)
        t = time.perf_counter()
        step.wait()
        out[search] = {**_quantiles(times), "background_done_s": time.perf_counter() - t}
        print(search, out[search], flush=True)
    return out


def imagine_latency(step, walks: np.ndarray, seconds: float) -> dict:
    """p50/p99 of `imagine` on single states along `walks`, for about `seconds` (at least one walk)."""
    times, stop = [], time.perf_counter() + seconds
    while True:
        for walk in walks:
            step.reset()
            for q in walk:
                t = time.perf_counter()
                step.imagine(q)
                times.append(time.perf_counter() - t)
        if time.perf_counter() > stop:
            break
    return {**_quantiles(times), "background_running_at_end": step.pending}


def refit_latency(D: History, detectors, seconds: float) -> dict:
    """`imagine` latency with and without a background refit (index and detector)."""
    walks = outward_walks(D, 20, 50, seed=3)
    out = {}
    for detector, params in detectors:
        step = ioda.build(D, detector, "l1", "hulltree", detector_params=params)
        imagine_latency(step, walks[:2], 0)  # warm-up
        idle = imagine_latency(step, walks, seconds)
        t = time.perf_counter()
        step.extend(_rollouts(1, D.dim, seed=9)[0])
        busy = imagine_latency(step, walks, seconds)
        step.wait()
        out[detector] = {"idle": idle, "during_refit": busy, "params": params,
                         "refit_s": time.perf_counter() - t}
        print(detector, out[detector], flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="|D|")
    parser.add_argument("--dim", type=int, default=8)
    parser.add_argument("--extensions", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=10.0, help="per imagine measurement")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    t0 = time.time()
    D = trajectories(args.n, args.dim, steps=100, seed=0)
    load_before = os.getloadavg()
    extend = extend_costs(D, [("hulltree", {}), ("brute", {}), ("faiss", {"index": "flat"})],
                          args.extensions)
    refit = refit_latency(D, [("iforest", {}), ("deep_svdd", {"epochs": 1})], args.seconds)
    result = {"n": args.n, "dim": args.dim, "rollout_steps": 100, "extensions": args.extensions,
              "extend_on_calling_thread": extend, "imagine_single_state_hulltree": refit,
              "load_average_before": load_before, "load_average_after": os.getloadavg(),
              "cpus": os.cpu_count(), "machine": platform.processor() or platform.machine(),
              "wall_s": time.time() - t0,
              "targets": {"extend_ms": 5.0, "imagine_p99_during_refit_ms": 1.0}}
    atomic_write(args.out, lambda f: f.write(json.dumps(result, indent=2).encode()))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
