"""The carry the user expects: the robot replays the watched bed carry, whatever the cup does.

With ``task.carry=watched`` the robot's x, y, z commands are those of the bed carry in D,
step by step, open loop: the policy never sees the tilted cup. It is the behaviour the
paper's users expected, so it is the reference for what a user's plan can reach at best
(an IODA whose imagined states were exactly the watched carry's would do the same).
"""

from __future__ import annotations

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.tasks.pour.history import BED_EPISODE


class WatchedCarry:
    """``obs -> action``: the watched bed carry's action at the env's current step.

    Args:
        history: D, with ``actions``; its episode ``BED_EPISODE`` is replayed.
        env: the pour env whose step count since reset indexes the carry.
    """

    def __init__(self, history: History, env):
        if history.actions is None:
            raise IODAError("task.carry=watched needs a history with actions (the bed carry's)")
        rows = history.episode_ids == BED_EPISODE
        if not rows.any():
            raise IODAError(f"task.carry=watched: the history has no bed carry (episode {BED_EPISODE})")
        self.actions = np.asarray(history.actions[rows], dtype=np.float32)
        self.env = env.unwrapped

    def __call__(self, obs) -> np.ndarray:
        k = int(self.env._steps)
        if k >= len(self.actions):  # the carry is over: stand still at its end
            return np.zeros(self.actions.shape[1], dtype=np.float32)
        return self.actions[k].copy()
