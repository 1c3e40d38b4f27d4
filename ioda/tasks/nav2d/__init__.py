"""The paper's 2D navigation example (Simulation Example, Fig. 2), as a task plugin.

Shipped with the package: five SAC policies per variant under ``policies/`` (training
seeds 0-4, one training setup: see [ioda.tasks.nav2d.train][]) and, under
``histories/``, 500 rollouts of each (the history D the simulated user has watched:
it comes from the policy the run uses). ``task.policy_seed`` selects one. The env is
registered with gymnasium as ``ioda/Nav2D-v0``. Registering the task imports nothing
heavy: the task's module loads the policy only in ``setup``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium

from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import check_int
from ioda.tasks.nav2d.env import VARIANTS

ENV_ID = "ioda/Nav2D-v0"
PACKAGE_DIR = Path(__file__).resolve().parent

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="ioda.tasks.nav2d.env:Nav2DEnv")


POLICY_SEEDS = (0, 1, 2, 3, 4)


def policy_path(variant: str, seed: int = 0) -> Path:
    """The shipped SAC policy zip of ``variant`` trained with ``seed``."""
    _check(variant, seed)
    return PACKAGE_DIR / "policies" / f"{variant}_seed{seed}.zip"


def history_path(variant: str, seed: int = 0) -> Path:
    """The shipped history ``.npz``: rollouts of the policy of ``variant`` and ``seed``."""
    _check(variant, seed)
    return PACKAGE_DIR / "histories" / f"{variant}_seed{seed}.npz"


def _check(variant: str, seed: int) -> None:
    if variant not in VARIANTS:
        raise IODAError(f"unknown nav2d variant {variant!r}; available: {', '.join(VARIANTS)}")
    check_int(f"a policy seed (shipped: {', '.join(map(str, POLICY_SEEDS))})", seed, low=0)


@hookimpl
def register_tasks():
    from ioda.tasks.nav2d.task import Nav2D

    return [Nav2D]


__all__ = ["ENV_ID", "POLICY_SEEDS", "VARIANTS", "history_path", "policy_path"]
