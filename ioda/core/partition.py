"""Which axes of the action vector the user drives and which the policy drives."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.validation import check_int, check_ints


@dataclass(frozen=True)
class Partition:
    """Disjoint user and robot axes of an action vector of length ``action_dim``.

    Axes not listed as user axes belong to the robot when ``robot_axes`` is omitted.

    Example:
        >>> p = Partition(user_axes=[0], action_dim=2)
        >>> p.robot_axes
        (1,)
        >>> p.compose(user_action=[0.5], robot_action=[0.1, -0.3]).tolist()
        [0.5, -0.3]
    """

    user_axes: Sequence[int]
    action_dim: int
    robot_axes: Sequence[int] | None = None

    def __post_init__(self):
        check_int("action_dim", self.action_dim, low=1)
        user = self._axes(self.user_axes, "user_axes")
        robot = (
            tuple(a for a in range(self.action_dim) if a not in user)
            if self.robot_axes is None
            else self._axes(self.robot_axes, "robot_axes")
        )
        overlap = sorted(set(user) & set(robot))
        if overlap:
            raise IODAError(f"user_axes and robot_axes overlap on axes {overlap}; they must be disjoint")
        if not user:
            raise IODAError("user_axes is empty; the user must control at least one axis")
        object.__setattr__(self, "user_axes", user)
        object.__setattr__(self, "robot_axes", robot)

    def _axes(self, axes, label) -> tuple[int, ...]:
        if isinstance(axes, str | bytes) or not isinstance(axes, Sequence | np.ndarray):
            raise IODAError(f"{label} must be a sequence of integer axes, got {axes!r}")
        out = check_ints(label, axes)  # integers only: nothing is rounded or parsed
        bad = [a for a in out if not 0 <= a < self.action_dim]
        if bad:
            raise IODAError(f"{label} {bad} out of range; valid axes are 0..{self.action_dim - 1}")
        if len(set(out)) != len(out):
            raise IODAError(f"{label} {list(out)} repeats an axis")
        return out

    def compose(self, user_action, robot_action) -> np.ndarray:
        """The full action: user axes from ``user_action``, robot axes from ``robot_action``.

        ``user_action`` holds one value per user axis; ``robot_action`` is a full action
        vector (as a policy outputs it), of which only the robot axes are kept. Axes that
        belong to neither side are zero. A missing, non-numeric or non-finite action is
        refused, naming who produced it.
        """
        user = _action(user_action, "user_action (the user's command)")
        robot = _action(robot_action, "robot_action (the policy's output)")
        if user.shape != (len(self.user_axes),):
            raise IODAError(
                f"user_action must have {len(self.user_axes)} value(s) for axes "
                f"{list(self.user_axes)}, got shape {np.shape(user_action)}"
            )
        if robot.shape != (self.action_dim,):
            raise IODAError(
                f"robot_action must be a full action of length {self.action_dim}, "
                f"got shape {np.shape(robot_action)}"
            )
        action = np.zeros(self.action_dim)
        action[list(self.user_axes)] = user
        action[list(self.robot_axes)] = robot[list(self.robot_axes)]
        if not np.isfinite(action).all():
            who = "user_action (the user's command)" if not np.isfinite(user).all() else \
                "robot_action (the policy's output)"
            raise IODAError(f"{who} is not finite: {action.tolist()}; a NaN or inf never "
                            "reaches the env")
        return action


def _action(value, who: str) -> np.ndarray:
    if value is None:
        raise IODAError(f"{who} is None; expected an array of numbers")
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu":
        raise IODAError(f"{who} must be numeric, got dtype {arr.dtype} ({value!r})")
    return arr.astype(np.float64).reshape(-1)
