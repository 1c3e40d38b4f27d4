"""A gymnasium wrapper that turns any env into a partitioned-control env."""

from __future__ import annotations

import logging
from typing import Any

import gymnasium as gym
import numpy as np

from ioda.core.controller import Controller
from ioda.core.errors import IODAError

log = logging.getLogger("ioda")


class PartitionedControl(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Expose only the user's axes as the action space; the controller drives the rest.

    Each ``step(user_action)`` asks the controller for the full action from the latest
    real observation (through IODA when the condition is ``ioda``) and steps the
    wrapped env. The controller's info (``ood``, ``distance``, ...) is merged into the
    step's info under the ``ioda`` key; the time the IODA step took is kept out of it,
    so that info stays deterministic, and in ``last_ioda_seconds`` instead; the full
    action sent to the env is ``last_action``. Resetting the env resets the controller
    (its failure predicate and the IODA step's per-episode state).

    Args:
        env: an env with a ``Box`` action space of the partition's ``action_dim``.
        controller: the partitioned controller of one condition.
        clip: clip the full action to the env's action bounds (the default; each clip
            that changes an action is logged at debug level and counted in
            ``clipped_steps``). With ``clip=False`` an out-of-bounds action is an error.

    Example:
        >>> env = PartitionedControl(gym.make("MountainCarContinuous-v0"), controller)  # doctest: +SKIP
    """

    def __init__(self, env: gym.Env, controller: Controller, clip: bool = True):
        gym.utils.RecordConstructorArgs.__init__(self, clip=clip)
        # recorded, not deep-copied as gymnasium would: the controller holds D and its index
        self._saved_kwargs["controller"] = controller
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or space.shape != (controller.partition.action_dim,):
            raise IODAError(
                f"the env's action space must be a Box of shape ({controller.partition.action_dim},) "
                f"to match the partition, got {space}"
            )
        axes = list(controller.partition.user_axes)
        self.action_space = gym.spaces.Box(space.low[axes], space.high[axes], dtype=space.dtype)
        self.controller = controller
        self.clip = bool(clip)
        self._obs: np.ndarray | None = None
        self.last_ioda_seconds = 0.0
        self.last_action: np.ndarray | None = None
        self.clipped_steps = 0

    def reset(self, **kwargs) -> tuple[Any, dict]:
        obs, info = self.env.reset(**kwargs)
        self.controller.reset()
        self._obs = obs
        return obs, info

    def step(self, user_action):
        if self._obs is None:
            raise IODAError("call reset() before step()")
        action, ctrl_info = self.controller.act(self._obs, user_action)
        self.last_ioda_seconds = ctrl_info.pop("ioda_seconds")
        space = self.env.action_space
        if self.clip:
            clipped = np.clip(action, space.low, space.high)
            if not np.array_equal(clipped, action):
                self.clipped_steps += 1
                log.debug("clipped action %s to the env's bounds: %s", action.tolist(),
                          clipped.tolist())
            action = clipped
        elif not (np.all(action >= space.low) and np.all(action <= space.high)):
            raise IODAError(f"action {action.tolist()} is outside the env's action bounds "
                            f"[{space.low.tolist()}, {space.high.tolist()}]; pass clip=True to clip")
        action = action.astype(space.dtype)
        self.last_action = action
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._obs = obs
        return obs, reward, terminated, truncated, {**info, "ioda": ctrl_info}
