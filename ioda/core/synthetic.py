"""Trajectory-like synthetic histories for checks, tests and benchmarks."""

from __future__ import annotations

import numpy as np

from ioda.core.history import History


def trajectories(n_states: int, dim: int, *, steps: int = 100, seed: int = 0) -> History:
    """Smooth goal-directed rollouts: each episode drifts from a start toward a goal.

    States lie on curves like real rollouts do, not as uniform noise, which matters to
    trees and graphs. Returns a [`History`][ioda.core.history.History] with episode ids
    and next states.

    Example:
        >>> h = trajectories(1000, 4, seed=0)
        >>> h.states.shape, h.n_episodes
        ((1000, 4), 10)
    """
    rng = np.random.default_rng(seed)
    n_episodes = -(-n_states // steps)
    t = np.linspace(0.0, 1.0, steps + 1)[None, :, None]
    start = rng.uniform(-1, 1, size=(n_episodes, 1, dim))
    goal = rng.uniform(-1, 1, size=(n_episodes, 1, dim))
    ease = 3 * t**2 - 2 * t**3
    wobble = 0.1 * np.sin(2 * np.pi * (t * rng.uniform(0.5, 2, (n_episodes, 1, dim))
                                       + rng.uniform(0, 1, (n_episodes, 1, dim))))
    path = start + (goal - start) * ease + wobble * np.sin(np.pi * t)
    path += 0.005 * np.cumsum(rng.normal(size=path.shape), axis=1)
    states = path[:, :-1].reshape(-1, dim)[:n_states]
    next_states = path[:, 1:].reshape(-1, dim)[:n_states]
    ids = np.repeat(np.arange(n_episodes), steps)[:n_states]
    return History(states, episode_ids=ids, next_states=next_states)


def far_states(history: History, n: int, *, scale: float = 3.0, seed: int = 0) -> np.ndarray:
    """States well outside the history's bounding box, ``scale`` spans away from it."""
    rng = np.random.default_rng(seed)
    lo, hi = history.states.min(0), history.states.max(0)
    span = np.maximum(hi - lo, 1e-6)
    direction = rng.choice([-1.0, 1.0], size=(n, history.dim))
    return (lo + hi) / 2 + direction * span * scale * rng.uniform(1.0, 1.5, size=(n, history.dim))


def outward_walks(history: History, n_walks: int, steps: int, *, reach: float = 3.0,
                  seed: int = 0) -> np.ndarray:
    """States in control-loop order: walks from states of D outward, `(n_walks, steps, d)`.

    Each walk starts at a random state of D and moves in equal steps along a direction
    away from D's mean (with noise), until it is `reach` spans of D's bounding box out:
    the first states are next to D, the last far outside it, each close to the one
    before, as a state drifting out of the familiar region is.

    Example:
        >>> outward_walks(trajectories(500, 3), 2, 10).shape
        (2, 10, 3)
    """
    rng = np.random.default_rng(seed)
    states = history.states
    span = np.maximum(states.max(0) - states.min(0), 1e-6)
    start = states[rng.integers(0, len(states), n_walks)]
    direction = (start - states.mean(0)) / span + rng.normal(scale=0.5, size=start.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True) + 1e-12
    t = np.linspace(0.0, reach, steps)[None, :, None]
    return start[:, None, :] + t * (direction * span)[:, None, :]
