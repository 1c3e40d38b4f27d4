"""The user's expected next state W(s) in the pour task, and how far the robot strays from it.

As in :mod:`ioda.tasks.nav2d.expectation`, a user who meets a state they have not seen
expects the robot to act as it did in the closest state they have seen:

1. find the state ``s_D`` of the history D closest to ``s`` (L1 over whole states);
2. take the displacement D recorded there, ``delta = next_state(s_D) - s_D``;
3. on the user's part of the state, the wrist, replace it by the effect of the user's own
   command ``u``: the roll moves by ``u * MAX_ROLL_RATE * CONTROL_DT`` and the roll-rate
   entry becomes ``u`` (it is stored divided by the maximum rate);
4. ``W(s) = s + delta``.

The expectation deviation of a step is the L1 distance ``d(W(s), s')`` to the next state
``s'`` that actually followed. While the cup is in distribution it is small; once the user
rolls the cup far beyond anything in D, it measures how differently from the nearest
familiar carry the robot moves (RL), stops (STOP) or keeps going (IODA).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ioda.core.history import History
from ioda.core.validation import IODAError
from ioda.tasks.pour.env import CONTROL_DT, MAX_ROLL_RATE

ROLL, ROLL_RATE = 3, 7  # the wrist entries of the observation (rad, rate / MAX_ROLL_RATE)


class UserExpectation:
    """W over one history, with its L1 index built once.

    Args:
        history: the history D, with ``next_states``.

    Example:
        >>> import numpy as np
        >>> D = History(np.zeros((2, 8)), next_states=np.full((2, 8), 0.01))
        >>> w = UserExpectation(D).expected_next_state(np.zeros(8), [1.0])
        >>> round(float(w[0]), 3), round(float(w[3]), 3), float(w[7])
        (0.01, 0.075, 1.0)
    """

    def __init__(self, history: History):
        if history.next_states is None:
            raise IODAError("the history has no next_states; W(s) needs them (create it with "
                            "python -m ioda.tasks.pour.history)")
        if history.dim != 8:
            raise IODAError(f"pour states have 8 entries, the history has {history.dim}")
        self.history = history
        self.tree = cKDTree(history.states)

    def expected_next_state(self, s, user_action) -> np.ndarray:
        """W(s) for the state ``s`` ``(8,)`` and the user's roll-rate command (one value)."""
        s = np.asarray(s, dtype=np.float64).reshape(-1)
        _, i = self.tree.query(s, k=1, p=1)
        delta = (self.history.next_states[i] - self.history.states[i]).astype(np.float64)
        u = float(np.clip(np.asarray(user_action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        delta[ROLL] = u * MAX_ROLL_RATE * CONTROL_DT
        delta[ROLL_RATE] = u - s[ROLL_RATE]
        return s + delta

    def deviation(self, s, user_action, s_next) -> float:
        """``d(W(s), s')``: L1 distance from the expected to the actual next state."""
        w = self.expected_next_state(s, user_action)
        return float(np.abs(w - np.asarray(s_next, dtype=np.float64).reshape(-1)).sum())
