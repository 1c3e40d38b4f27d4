"""A user's expected next state W(s) that does not share IODA's projection rule.

[UserExpectation][ioda.core.expectation.UserExpectation] takes the displacement of the
one state of D nearest to ``s``: the rule IODA projects with. A benchmark score computed
with it favours every method that projects more (flag every state and the deviation is
near zero by construction). [PhaseExpectation][ioda.core.dynamics.PhaseExpectation]
is a forward model of the watched rollouts instead: a Nadaraya-Watson kernel regression
of the displacement ``s' - s`` recorded in D on a few *phase* features of the state,
chosen by the task (nav2d: how far the goal still is along y). Every transition of D
with a similar phase contributes, weighted by a Gaussian kernel; the state's other
coordinates (where the user has taken the robot) do not enter. So W says "the robot
keeps doing what it did at this point of the task", the paper's model of a user who has
only watched successful rollouts.

For a state ``s`` and the user's command ``u``:

1. ``phi = features(s)``, standardised by the features' spread over D;
2. ``delta = sum_i K(phi, phi_i) * (s'_i - s_i) / sum_i K(phi, phi_i)``, with
   ``K = exp(-|phi - phi_i|^2 / (2 h^2))`` over (a seeded subsample of) D;
3. ``W = user_effect(s + delta, s, u)``: the user's own axes move by what the command
   does;
4. the deviation of a step is the L1 distance ``d(W(s), s')``.

The bandwidth ``h`` (in standard deviations of the features) is chosen, unless given,
by 3-fold cross-validation over D's episodes: the value of `BANDWIDTHS` whose
regression on (2,000 sampled transitions of) the other folds predicts (200 sampled
transitions of) held-out episodes' displacements best, in L1.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.expectation import UserEffect
from ioda.core.history import History
from ioda.core.validation import check_int

Features = Callable[[np.ndarray], np.ndarray]
BANDWIDTHS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5)
FOLDS, CV_TEST, CV_TRAIN = 3, 200, 2000  # cross-validation: folds, and transitions sampled


def _squared_distances(phi: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances ``(n, m)`` of queries ``phi`` to ``points``."""
    return ((phi[:, None, :] - points[None, :, :]) ** 2).sum(-1)


def _weights(phi: np.ndarray, points: np.ndarray, h: float,
             squared: np.ndarray | None = None) -> np.ndarray:
    """Normalised Gaussian kernel weights ``(n, m)`` of queries ``phi`` on ``points``
    (``squared``: their squared distances, where already computed)."""
    squared = _squared_distances(phi, points) if squared is None else squared
    sq = squared / (2 * h * h)
    sq -= sq.min(axis=1, keepdims=True)  # far from D the kernel underflows; keep its shape
    w = np.exp(-sq)
    return w / w.sum(axis=1, keepdims=True)


class PhaseExpectation:
    """W(s) by kernel regression of D's displacements on the task's phase features.

    Args:
        history: the history D, with ``next_states``.
        user_effect: ``(w, s, u) -> w``: sets the entries of ``w`` that the user's
            command ``u`` drives (as for [UserExpectation][ioda.core.expectation.UserExpectation]).
        features: ``(n, d) -> (n, k)`` phase features of states; None: the whole state.
        bandwidth: kernel width in standard deviations of the features; None: chosen by
            cross-validation over D's episodes from `BANDWIDTHS` (see above).
        max_points: at most this many transitions of D (a seeded draw) are kept.
        seed: seeds that draw and the cross-validation folds.

    Example:
        >>> import numpy as np
        >>> s = np.stack([np.zeros(50), np.linspace(0, 1, 50)], 1)
        >>> D = History(s, next_states=s + [0.0, 0.1])
        >>> def effect(w, s, u):
        ...     w[0] = s[0] + u[0]
        ...     return w
        >>> W = PhaseExpectation(D, effect, features=lambda x: x[:, 1:], bandwidth=0.1)
        >>> np.round(W.expected_next_state([5.0, 0.5], [1.0]), 6).tolist()
        [6.0, 0.6]
    """

    def __init__(self, history: History, user_effect: UserEffect, features: Features | None = None,
                 bandwidth: float | None = None, max_points: int = 4000, seed: int = 0):
        if not isinstance(history, History):
            raise IODAError(f"history must be an ioda.History, got {type(history).__name__}")
        if history.next_states is None:
            raise IODAError("the history has no next_states; W(s) needs each state's successor")
        if bandwidth is not None and not bandwidth > 0:
            raise IODAError(f"bandwidth must be positive (or None to choose it), got {bandwidth!r}")
        check_int("max_points", max_points, low=2)
        self.user_effect = user_effect
        self.features = features if features is not None else (lambda x: x)
        self.dim = history.dim
        rng = np.random.default_rng(seed)
        rows = np.arange(len(history))
        if len(rows) > max_points:
            rows = np.sort(rng.choice(len(rows), size=max_points, replace=False))
        states = np.asarray(history.states[rows], dtype=np.float64)
        self._delta = np.asarray(history.next_states[rows], dtype=np.float64) - states
        phi = self._phi(states)
        self._mean, self._scale = phi.mean(0), phi.std(0) + 1e-12
        self._points = (phi - self._mean) / self._scale
        episodes = np.asarray(history.episode_ids[rows])
        self.bandwidth = float(bandwidth) if bandwidth is not None else \
            self._cross_validate(episodes, rng)

    def _phi(self, states: np.ndarray) -> np.ndarray:
        phi = np.asarray(self.features(states), dtype=np.float64)
        if phi.ndim != 2 or len(phi) != len(states) or not np.isfinite(phi).all():
            raise IODAError(f"features must map ({len(states)}, d) states to finite "
                            f"({len(states)}, k) features, got shape {phi.shape}")
        return phi

    def _cross_validate(self, episodes: np.ndarray, rng: np.random.Generator) -> float:
        """The grid bandwidth with the least held-out L1 error, 5 folds over episodes."""
        ids = np.unique(episodes)
        if len(ids) < 2:
            return BANDWIDTHS[len(BANDWIDTHS) // 2]
        fold_of = dict(zip(rng.permutation(ids), np.arange(len(ids)) % min(FOLDS, len(ids)),
                           strict=True))
        folds = np.array([fold_of[e] for e in episodes])
        errors = np.zeros(len(BANDWIDTHS))
        for k in np.unique(folds):
            test, train = np.flatnonzero(folds == k), np.flatnonzero(folds != k)
            # Samples of each side: enough to rank the grid, in bounded time and memory.
            test = rng.choice(test, size=min(len(test), CV_TEST), replace=False)
            train = rng.choice(train, size=min(len(train), CV_TRAIN), replace=False)
            squared = _squared_distances(self._points[test], self._points[train])
            for j, h in enumerate(BANDWIDTHS):
                pred = (_weights(self._points[test], self._points[train], h, squared)
                        @ self._delta[train])
                errors[j] += np.abs(pred - self._delta[test]).sum()
        return float(BANDWIDTHS[int(np.argmin(errors))])

    def expected_displacement(self, states) -> np.ndarray:
        """The watched displacement ``(n, d)`` at the phase of each of ``states`` ``(n, d)``."""
        s = np.asarray(states, dtype=np.float64)
        if s.ndim != 2 or s.shape[1] != self.dim:
            raise IODAError(f"states must have shape (n, {self.dim}), got {s.shape}")
        phi = (self._phi(s) - self._mean) / self._scale
        return _weights(phi, self._points, self.bandwidth) @ self._delta

    def expected_next_state(self, s, user_action) -> np.ndarray:
        """W(s) for the state ``s`` ``(d,)`` and the user's command ``(k,)``."""
        s = np.asarray(s, dtype=np.float64).reshape(-1)
        if s.shape != (self.dim,):
            raise IODAError(f"s must be one state of dimension {self.dim}, got shape {np.shape(s)}")
        u = np.asarray(user_action, dtype=np.float64).reshape(-1)
        return self.user_effect(s + self.expected_displacement(s[None])[0], s, u)

    def deviation(self, s, user_action, s_next) -> float:
        """``d(W(s), s')``: L1 distance from the expected to the actual next state."""
        w = self.expected_next_state(s, user_action)
        return float(np.abs(w - np.asarray(s_next, dtype=np.float64).reshape(-1)).sum())
