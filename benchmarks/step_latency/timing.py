"""Percentiles of single calls and throughput of batches (callers hold one thread)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

MIN_CALLS = 20
BATCH = 1024


def percentiles(ns: Sequence[int]) -> tuple[float, float]:
    """p50 and p99 in microseconds of times in nanoseconds."""
    us = np.asarray(ns, dtype=np.float64) / 1e3
    return float(np.percentile(us, 50)), float(np.percentile(us, 99))


def time_calls(fn: Callable[[np.ndarray], Any], queries: list[np.ndarray], repeats: int,
               budget_s: float) -> tuple[float, float, int]:
    """p50 and p99 in microseconds of ``fn(q)`` over ``queries`` (cycled), and the count.

    After a warm-up; stops early after ``budget_s`` seconds (with at least 20 calls).
    """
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
    return (*percentiles(ns), len(ns))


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
