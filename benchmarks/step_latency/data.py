"""Histories and query states for the latency benchmark."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.signal import lfilter

EPISODE_LEN = 500
N_TASKS = 8
HISTORIES = ("smooth", "random-walk")


def rollouts(n: int, d: int, seed: int, stream: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` states of goal-directed episodes, and each state's episode id.

    A handful of task families (start and goal of each, from ``seed`` only); each episode
    drifts from a perturbed start to a perturbed goal, plus a mixture of sinusoids and a
    smoothed random walk. ``stream=1`` gives fresh rollouts of the same tasks.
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


def random_walks(n: int, d: int, seed: int, stream: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` states of rollouts that wander in all ``d`` dimensions, and their episode ids.

    Each episode starts uniformly in [-1, 1]^d and integrates a velocity that is
    AR(1)-filtered Gaussian noise: harsher for a search than smooth start-goal curves,
    because the states fill the region instead of lying on a few curves.
    """
    rng = np.random.default_rng([seed, 5 + stream])
    n_ep = -(-n // EPISODE_LEN)
    start = rng.uniform(-1, 1, (n_ep, 1, d))
    velocity = lfilter([1.0], [1.0, -0.9], rng.normal(scale=0.01, size=(n_ep, EPISODE_LEN, d)),
                       axis=1)
    S = start + np.cumsum(velocity, axis=1)
    ids = np.repeat(np.arange(n_ep), EPISODE_LEN)
    return S.reshape(-1, d)[:n], ids[:n]


def history_states(kind: str, n: int, d: int, seed: int, stream: int = 0):
    """States and episode ids of a history of ``kind`` (one of `HISTORIES`)."""
    if kind == "smooth":
        return rollouts(n, d, seed, stream)
    if kind == "random-walk":
        return random_walks(n, d, seed, stream)
    raise ValueError(f"unknown history {kind!r}; choose from {list(HISTORIES)}")


def _rays(D: np.ndarray, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random states of D and unit directions outward from D's mean (with noise), per axis spread."""
    mu = D.mean(0)
    S = D[rng.integers(0, len(D), count)]
    U = (S - mu) / (D.std(0) + 1e-12)
    U /= np.linalg.norm(U, axis=1, keepdims=True) + 1e-12
    U += 0.5 * rng.normal(size=U.shape) / math.sqrt(D.shape[1])
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    return S, U


def boundary_radii(D: np.ndarray, scorer: Callable[[np.ndarray], np.ndarray], threshold: float,
                   S: np.ndarray, U: np.ndarray) -> np.ndarray:
    """How far along each ray (in units of D's per-axis spread) ``scorer`` first exceeds ``threshold``.

    Lengths grow geometrically (12% steps), so the point at the radius lies just past the
    detector's boundary; NaN where the ray never crosses it.
    """
    sd = D.std(0) + 1e-12
    radius = np.full(len(S), np.nan)
    todo = np.ones(len(S), dtype=bool)
    for r in np.geomspace(0.005, 10.0, 66) * math.sqrt(D.shape[1]):
        if not todo.any():
            break
        hit = scorer(S[todo] + r * U[todo] * sd) > threshold
        rows = np.flatnonzero(todo)[hit]
        radius[rows] = r
        todo[rows] = False
    return radius


def push_out(D: np.ndarray, scorer: Callable[[np.ndarray], np.ndarray], threshold: float,
             count: int, rng: np.random.Generator) -> np.ndarray:
    """States of D pushed along a ray until ``scorer`` first exceeds ``threshold``.

    Each returned state lies just past the detector's boundary; rays that never cross
    are dropped.
    """
    S, U = _rays(D, 2 * count, rng)
    r = boundary_radii(D, scorer, threshold, S, U)
    ok = np.isfinite(r)
    return (S[ok] + r[ok, None] * U[ok] * (D.std(0) + 1e-12))[:count]


def walks_out(D: np.ndarray, scorer: Callable[[np.ndarray], np.ndarray], threshold: float,
              count: int, steps: int, rng: np.random.Generator, *, reach: float = 4.0) -> np.ndarray:
    """Walks ``(count, steps, d)`` from just past the detector's boundary out to ``reach`` x as far.

    Each walk follows one ray of `push_out` in equal steps, from the radius where the
    detector first flags it to ``reach`` times that radius: the states a control loop
    sees while the user drives the robot away from the familiar region.
    """
    S, U = _rays(D, 4 * count, rng)
    r = boundary_radii(D, scorer, threshold, S, U)
    ok = np.flatnonzero(np.isfinite(r))[:count]
    t = np.linspace(1.0, reach, steps)
    sd = D.std(0) + 1e-12
    return S[ok, None] + (r[ok, None, None] * t[None, :, None]) * (U[ok] * sd)[:, None]


def at_gap(D: np.ndarray, oracle, unit: float, gap: float, count: int,
           rng: np.random.Generator) -> np.ndarray:
    """States of D pushed along rays (as in `push_out`) to ``gap`` spacings from D.

    Bisection on each ray's length against the exact distance; states that end more than
    10% off the target are dropped.
    """
    S, U = _rays(D, 2 * count, rng)
    U = U * (D.std(0) + 1e-12)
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
