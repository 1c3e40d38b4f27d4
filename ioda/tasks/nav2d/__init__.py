"""The paper's 2D navigation example (Simulation Example, Fig. 2), as a task plugin.

Shipped with the package: SAC policies for both variants under ``policies/`` and 1000
rollouts of each under ``histories/`` (the history D the simulated user has watched). The
env is registered with gymnasium as ``ioda/Nav2D-v0``. Registering the task imports
nothing heavy: the task's module loads the policy only in ``setup``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium

from ioda.core.hookspecs import hookimpl
from ioda.core.validation import IODAError
from ioda.tasks.nav2d.env import VARIANTS

ENV_ID = "ioda/Nav2D-v0"
PACKAGE_DIR = Path(__file__).resolve().parent

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="ioda.tasks.nav2d.env:Nav2DEnv")


def policy_path(variant: str) -> Path:
    """The shipped SAC policy zip of ``variant``."""
    _check_variant(variant)
    return PACKAGE_DIR / "policies" / f"{variant}.zip"


def history_path(variant: str) -> Path:
    """The shipped history ``.npz`` of ``variant``."""
    _check_variant(variant)
    return PACKAGE_DIR / "histories" / f"{variant}.npz"


def _check_variant(variant: str) -> None:
    if variant not in VARIANTS:
        raise IODAError(f"unknown nav2d variant {variant!r}; available: {', '.join(VARIANTS)}")


@hookimpl
def register_tasks():
    from ioda.tasks.nav2d.task import Nav2D

    return [Nav2D]


__all__ = ["ENV_ID", "VARIANTS", "history_path", "policy_path"]
