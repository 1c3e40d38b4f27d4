"""The user's expected next state W(s), and how far the robot strays from it.

The paper (Problem Setting) assumes a user who, in a state they have not seen, expects
the robot to act as it did in the closest state they have seen. Here that reads:

1. find the state ``s_D`` of the history D closest to ``s`` (L1 over whole states);
2. take the displacement D recorded there, ``delta = next_state(s_D) - s_D``;
3. on the user's axes, replace it by the effect of the user's own command
   (``x`` moves by ``u * max_speed``);
4. ``W(s) = s + delta``.

The expectation deviation of a step is the L1 distance ``d(W(s), s')`` to the next state
``s'`` that actually followed; in Nav2D only the robot's y (the policy's axis) can
contribute, since x follows the user's command exactly and the goal never moves.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ioda.core.history import History
from ioda.tasks.nav2d.env import Nav2DEnv

USER_AXES = (0,)  # the user's action axis 0 (vx) moves state axis 0 (x)


def expected_next_state(tree: cKDTree, history: History, s, user_action,
                        env: Nav2DEnv) -> np.ndarray:
    """W(s): ``s`` plus the displacement of its nearest state of D, the user's axes overridden.

    Args:
        tree: a ``cKDTree`` over ``history.states`` (queried with L1, ``p=1``).
        history: the history D, with ``next_states``.
        s: the current state ``(d,)``.
        user_action: the user's command, one value per user axis, in action units.
        env: the (unwrapped) env, for ``max_speed`` and the plane bounds.
    """
    s = np.asarray(s, dtype=np.float64).reshape(-1)
    _, i = tree.query(s, k=1, p=1)
    delta = history.next_states[i] - history.states[i]
    u = np.clip(np.asarray(user_action, dtype=np.float64).reshape(-1), -1.0, 1.0)
    delta[list(USER_AXES)] = u * env.max_speed
    w = s + delta
    w[:2] = np.clip(w[:2], -env.plane, env.plane)
    return w


class UserExpectation:
    """W over one history, with its L1 index built once.

    Example:
        >>> exp = UserExpectation(history, env)  # doctest: +SKIP
        >>> exp.deviation(s, user_action, s_next)  # doctest: +SKIP
    """

    def __init__(self, history: History, env: Nav2DEnv):
        if history.next_states is None:
            raise ValueError("the history has no next_states; W(s) needs them (collect with "
                             "ioda.tasks.nav2d.collect)")
        self.history, self.env = history, env
        self.tree = cKDTree(history.states)

    def expected_next_state(self, s, user_action) -> np.ndarray:
        """W(s) for the state ``s`` and the user's command (see :func:`expected_next_state`)."""
        return expected_next_state(self.tree, self.history, s, user_action, self.env)

    def deviation(self, s, user_action, s_next) -> float:
        """``d(W(s), s')``: L1 distance from the expected to the actual next state."""
        w = self.expected_next_state(s, user_action)
        return float(np.abs(w - np.asarray(s_next, dtype=np.float64).reshape(-1)).sum())
