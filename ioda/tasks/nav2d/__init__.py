"""The paper's 2D navigation example (Simulation Example, Fig. 2), as ``ioda/Nav2D-v0``.

Shipped with the package: SAC policies for both variants under ``policies/`` and 1000
rollouts of each under ``histories/`` (the history D the simulated user has watched).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

from ioda.tasks.nav2d.env import VARIANTS, Nav2DEnv

ENV_ID = "ioda/Nav2D-v0"
PACKAGE_DIR = Path(__file__).resolve().parent

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="ioda.tasks.nav2d.env:Nav2DEnv")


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
        raise ValueError(f"unknown variant {variant!r}; expected one of {VARIANTS}")


__all__ = ["ENV_ID", "VARIANTS", "Nav2DEnv", "history_path", "policy_path"]
