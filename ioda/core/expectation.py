"""The user's expected next state W(s), and how far the robot strays from it.

The paper (Problem Setting) assumes a user who, in a state they have not seen, expects
the robot to act as it did in the closest state they have seen. For a state ``s`` and the
user's command ``u``:

1. find the state ``s_D`` of the history D closest to ``s`` (an Lp distance over whole
   states; L1 by default, the paper's);
2. take the displacement D recorded there, ``delta = next_state(s_D) - s_D``;
3. ``W = s + delta``, then the task's ``user_effect(W, s, u)`` replaces the entries the
   user's own command drives by what that command does (and clips to the state's bounds);
4. the expectation deviation of a step is the L1 distance ``d(W(s), s')`` to the state
   ``s'`` that actually followed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from ioda.core.errors import IODAError
from ioda.core.history import History

UserEffect = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class UserExpectation:
    """W over one history D, with its nearest-neighbour index built once.

    Args:
        history: the history D, with ``next_states``.
        user_effect: ``(w, s, u) -> w``: sets the entries of ``w = s + delta`` that the
            user's command ``u`` drives (and any bounds); may change ``w`` in place.
        p: the norm that finds ``s_D`` (1: L1, 2: L2).

    Example:
        >>> import numpy as np
        >>> D = History(np.zeros((2, 2)), next_states=np.array([[0.0, 0.1], [0.0, 0.1]]))
        >>> def effect(w, s, u):
        ...     w[0] = s[0] + 0.05 * u[0]
        ...     return w
        >>> UserExpectation(D, effect).expected_next_state(np.zeros(2), [1.0]).tolist()
        [0.05, 0.1]
    """

    def __init__(self, history: History, user_effect: UserEffect, p: float = 1):
        if not isinstance(history, History):
            raise IODAError(f"history must be an ioda.History, got {type(history).__name__}")
        if history.next_states is None:
            raise IODAError("the history has no next_states; W(s) needs each state's successor")
        if p not in (1, 2):
            raise IODAError(f"p must be 1 or 2, got {p!r}")
        self.history, self.user_effect, self.p = history, user_effect, p
        self.tree = cKDTree(history.states)
        self._delta = (history.next_states - history.states).astype(np.float64)

    def expected_next_state(self, s, user_action) -> np.ndarray:
        """W(s) for the state ``s`` ``(d,)`` and the user's command ``(k,)``."""
        s = np.asarray(s, dtype=np.float64).reshape(-1)
        if s.shape != (self.history.dim,):
            raise IODAError(f"s must be one state of dimension {self.history.dim}, got shape "
                            f"{np.shape(s)}")
        u = np.asarray(user_action, dtype=np.float64).reshape(-1)
        _, i = self.tree.query(s, k=1, p=self.p)
        return self.user_effect(s + self._delta[i], s, u)

    def deviation(self, s, user_action, s_next) -> float:
        """``d(W(s), s')``: L1 distance from the expected to the actual next state."""
        w = self.expected_next_state(s, user_action)
        return float(np.abs(w - np.asarray(s_next, dtype=np.float64).reshape(-1)).sum())
