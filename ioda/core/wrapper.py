"""A gymnasium wrapper that turns any env into a partitioned-control env."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ioda.core.controller import Controller
from ioda.core.validation import IODAError


class PartitionedControl(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Expose only the user's axes as the action space; the controller drives the rest.

    Each ``step(user_action)`` asks the controller for the full action from the latest
    real observation (through IODA when the condition is ``ioda``) and steps the
    wrapped env. The controller's info (``ood``, ``distance``, ...) is merged into the
    step's info under the ``ioda`` key; the time the IODA step took is kept out of it,
    so that info stays deterministic, and in ``last_ioda_seconds`` instead.

    Example:
        >>> env = PartitionedControl(gym.make("MountainCarContinuous-v0"), controller)  # doctest: +SKIP
    """

    def __init__(self, env: gym.Env, controller: Controller):
        gym.utils.RecordConstructorArgs.__init__(self, controller=controller)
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
        self._obs: np.ndarray | None = None
        self.last_ioda_seconds = 0.0

    def reset(self, **kwargs) -> tuple[Any, dict]:
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, user_action):
        if self._obs is None:
            raise IODAError("call reset() before step()")
        action, ctrl_info = self.controller.act(self._obs, user_action)
        self.last_ioda_seconds = ctrl_info.pop("ioda_seconds")
        space = self.env.action_space
        action = np.clip(action, space.low, space.high).astype(space.dtype)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._obs = obs
        return obs, reward, terminated, truncated, {**info, "ioda": ctrl_info}
