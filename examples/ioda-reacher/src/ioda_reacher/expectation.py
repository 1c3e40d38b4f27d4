"""The user's expected next state W(s) on the reacher: D's elbow, the user's own shoulder.

[ioda.UserExpectation][] starts from ``w = s + delta``, the displacement D recorded at
the state of D nearest ``s``: that is what the user expects of the elbow (the policy's
axis). [user_effect][ioda_reacher.expectation.user_effect] then replaces what the user's
own shoulder command decides:

1. the shoulder velocity follows the command through the response the user saw in D,
   ``dq0' = a * dq0 + b * u0 + c``, a least-squares fit over D's rows (states, the
   policy's shoulder commands, next states): [shoulder_response][ioda_reacher.expectation.shoulder_response];
2. the shoulder angle moves by one step at that velocity, ``q0' = q0 + DT * dq0'``;
3. the elbow angle is the one ``s + delta`` holds; the target does not move;
4. the cosines, sines and fingertip-to-target entries are recomputed from ``q0', q1'``,
   so W is a state the arm can be in.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from ioda import History, IODAError

from ioda_reacher import arm

UserEffect = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def shoulder_response(history: History) -> tuple[float, float, float]:
    """``(a, b, c)`` of ``dq0' = a * dq0 + b * u0 + c``, fitted by least squares on D.

    Raises:
        IODAError: the history lacks next states or actions, or its states are not
            ``Reacher-v5`` observations.
    """
    if history.next_states is None or history.actions is None:
        raise IODAError("the reacher history needs next_states and actions to fit the shoulder's "
                        "response to a command; collect it with python -m ioda_reacher.history")
    if history.dim != arm.OBS_DIM or history.actions.shape[1] != arm.ACTION_DIM:
        raise IODAError(f"the reacher history must hold Reacher-v5 states (dimension {arm.OBS_DIM}) "
                        f"and actions ({arm.ACTION_DIM}), got {history.dim} and "
                        f"{history.actions.shape[1]}")
    velocity = history.states[:, arm.SHOULDER_VEL]
    command = np.clip(history.actions[:, 0], -1.0, 1.0)
    X = np.column_stack([velocity, command, np.ones_like(velocity)])
    (a, b, c), *_ = np.linalg.lstsq(X, history.next_states[:, arm.SHOULDER_VEL], rcond=None)
    return float(a), float(b), float(c)


def user_effect(response: tuple[float, float, float]) -> UserEffect:
    """W's user part for the fitted shoulder ``response`` (see the module's steps 1-4)."""
    a, b, c = response

    def effect(w: np.ndarray, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        velocity = a * s[arm.SHOULDER_VEL] + b * float(np.clip(u[0], -1.0, 1.0)) + c
        q0 = arm.angles(s)[0] + arm.DT * velocity
        q1 = np.arctan2(w[arm.SIN][1], w[arm.COS][1])  # the elbow D leads the user to expect
        q = np.array([q0, q1])
        w[arm.COS], w[arm.SIN] = np.cos(q), np.sin(q)
        w[arm.TARGET] = s[arm.TARGET]
        w[arm.SHOULDER_VEL] = velocity
        w[arm.TIP_TO_TARGET] = arm.fingertip(q) - s[arm.TARGET]
        return w

    return effect
