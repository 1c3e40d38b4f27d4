"""Flower-watering task: carry a cup of beads over five bins on scales (the paper's study).

Importing this package registers the environment as ``ioda/Pour-v0`` (MuJoCo is imported
only when the env is made) and, through ``register_tasks``, the task plugin ``pour``.
"""

from pathlib import Path

import gymnasium

from ioda.core.hookspecs import hookimpl
from ioda.tasks.pour.model import BED_GOAL, BED_START, BIN_TARGET_G, BIN_X, PourLayout

CARRY_POLICY = Path(__file__).parent / "policies" / "carry.zip"
"""The shipped SAC carry policy (stable-baselines3 zip, trained with beads off)."""

ENV_ID = "ioda/Pour-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="ioda.tasks.pour.env:PourEnv")



@hookimpl
def register_tasks():
    from ioda.tasks.pour.task import Pour

    return [Pour]


__all__ = [
    "BED_GOAL",
    "BED_START",
    "BIN_TARGET_G",
    "BIN_X",
    "CARRY_POLICY",
    "ENV_ID",
    "PourLayout",
]
