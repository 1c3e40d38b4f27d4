"""Partitioned LunarLander (gymnasium's ``LunarLander-v3``, continuous), as a task plugin.

The user's pilot drives the side engines (action axis 1: where to land), a SAC policy
the main engine (axis 0: land softly); see [ioda.tasks.lander.task][]. Shipped with the
package: five SAC actors under ``policies/`` (training seeds 0-4, one setup: see
[ioda.tasks.lander.train][]) and, under ``histories/``, rollouts of each (the history D
the user has watched). ``task.policy_seed`` selects one. The env is registered with
gymnasium as ``ioda/Lander-v0``. Registering the task imports nothing heavy.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium

from ioda.core.hookspecs import hookimpl
from ioda.core.validation import check_int

ENV_ID = "ioda/Lander-v0"
PACKAGE_DIR = Path(__file__).resolve().parent
POLICY_SEEDS = (0, 1, 2, 3, 4)

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="ioda.tasks.lander.env:LanderEnv")


def policy_path(seed: int = 0) -> Path:
    """The shipped actor ``.npz`` trained with ``seed``."""
    check_int(f"a policy seed (shipped: {', '.join(map(str, POLICY_SEEDS))})", seed, low=0)
    return PACKAGE_DIR / "policies" / f"main_engine_seed{seed}.npz"


def history_path(seed: int = 0) -> Path:
    """The shipped history ``.npz``: rollouts of the policy trained with ``seed``."""
    check_int(f"a policy seed (shipped: {', '.join(map(str, POLICY_SEEDS))})", seed, low=0)
    return PACKAGE_DIR / "histories" / f"main_engine_seed{seed}.npz"


@hookimpl
def register_tasks():
    from ioda.tasks.lander.task import Lander

    return [Lander]


__all__ = ["ENV_ID", "POLICY_SEEDS", "history_path", "policy_path"]
