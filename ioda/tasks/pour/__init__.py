"""Flower-watering task: carry a cup of beads over five bins on scales (the paper's study).

Shipped with the package: three SAC carry policies (training seeds 0, 1, 2) under
``policies/`` and, under ``histories/``, the history D of each (the carries the simulated
user watched and the optimal rollouts the OOD detector is trained on). Importing this
package registers the environment as ``ioda/Pour-v0`` (MuJoCo is imported only when the
env is made) and, through ``register_tasks``, the task plugin ``pour``.
"""

from pathlib import Path

import gymnasium

from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import check_int
from ioda.tasks.pour.model import BED_GOAL, BED_START, BIN_TARGET_G, BIN_X, PourLayout

PACKAGE_DIR = Path(__file__).resolve().parent
POLICY_SEEDS: tuple[int, ...] = (0, 1, 2)
"""Training seeds of the shipped carry policies (``task.policy_seed``)."""

ENV_ID = "ioda/Pour-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="ioda.tasks.pour.env:PourEnv")


def policy_path(seed: int = 0) -> Path:
    """The shipped SAC carry policy zip of training seed ``seed`` (trained with beads off)."""
    return PACKAGE_DIR / "policies" / f"carry_seed{_check_seed(seed)}.zip"


def history_path(seed: int = 0) -> Path:
    """The shipped history D of the carry policy of training seed ``seed``."""
    return PACKAGE_DIR / "histories" / f"carry_seed{_check_seed(seed)}.npz"


def _check_seed(seed) -> int:
    seed = check_int("task.policy_seed", seed)
    if seed not in POLICY_SEEDS:
        raise IODAError(f"task.policy_seed={seed!r} has no shipped policy; shipped seeds: "
                        f"{', '.join(map(str, POLICY_SEEDS))} (or give task.policy and "
                        "task.history files)")
    return seed


@hookimpl
def register_tasks():
    from ioda.tasks.pour.task import Pour

    return [Pour]


__all__ = [
    "BED_GOAL",
    "BED_START",
    "BIN_TARGET_G",
    "BIN_X",
    "ENV_ID",
    "POLICY_SEEDS",
    "PourLayout",
    "history_path",
    "policy_path",
]
