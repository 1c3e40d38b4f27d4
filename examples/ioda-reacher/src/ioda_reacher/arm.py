"""The two-link arm of gymnasium's ``Reacher-v5``: its observation layout and kinematics.

A ``Reacher-v5`` observation ``(10,)`` holds:

    0, 1   cos q0, cos q1        shoulder and elbow angles (rad)
    2, 3   sin q0, sin q1
    4, 5   target x, y           fixed for the episode, within 0.2 of the shoulder
    6, 7   dq0, dq1              joint velocities (rad/s)
    8, 9   fingertip - target    x, y

The links are 0.1 and 0.11 long; one env step is ``DT = 0.02`` s.
"""

from __future__ import annotations

import numpy as np

ENV_ID = "Reacher-v5"
OBS_DIM, ACTION_DIM = 10, 2
COS, SIN, TARGET, QVEL, TIP_TO_TARGET = slice(0, 2), slice(2, 4), slice(4, 6), slice(6, 8), slice(8, 10)
SHOULDER_VEL, ELBOW_VEL = 6, 7
LINKS = (0.1, 0.11)
DT = 0.02


def angles(obs) -> np.ndarray:
    """The joint angles ``(q0, q1)`` from the observation's cosines and sines."""
    obs = np.asarray(obs, dtype=np.float64)
    return np.arctan2(obs[..., SIN], obs[..., COS])


def fingertip(q) -> np.ndarray:
    """The fingertip ``(x, y)`` of the joint angles ``q = (q0, q1)``."""
    q = np.asarray(q, dtype=np.float64)
    q0, q01 = q[..., 0], q[..., 0] + q[..., 1]
    return np.stack([LINKS[0] * np.cos(q0) + LINKS[1] * np.cos(q01),
                     LINKS[0] * np.sin(q0) + LINKS[1] * np.sin(q01)], axis=-1)


def fingertip_velocity(obs) -> np.ndarray:
    """The fingertip's velocity ``(vx, vy)`` in m/s: the arm's Jacobian times the joint velocities."""
    obs = np.asarray(obs, dtype=np.float64)
    q, dq = angles(obs), obs[..., QVEL]
    q0, q01 = q[..., 0], q[..., 0] + q[..., 1]
    dq0, dq01 = dq[..., 0], dq[..., 0] + dq[..., 1]
    return np.stack([-LINKS[0] * np.sin(q0) * dq0 - LINKS[1] * np.sin(q01) * dq01,
                     LINKS[0] * np.cos(q0) * dq0 + LINKS[1] * np.cos(q01) * dq01], axis=-1)


def distance(obs) -> np.ndarray:
    """The fingertip-to-target distance (m)."""
    return np.linalg.norm(np.asarray(obs, dtype=np.float64)[..., TIP_TO_TARGET], axis=-1)


def receding_speed(obs) -> np.ndarray:
    """How fast the fingertip moves away from the target (m/s; negative: toward it)."""
    obs = np.asarray(obs, dtype=np.float64)
    offset = obs[..., TIP_TO_TARGET]
    norm = np.maximum(np.linalg.norm(offset, axis=-1), 1e-9)
    return (offset * fingertip_velocity(obs)).sum(axis=-1) / norm


def wrap(angle) -> np.ndarray:
    """An angle wrapped into ``[-pi, pi)``."""
    return (np.asarray(angle, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi
