"""ioda-reacher: gymnasium's MuJoCo ``Reacher-v5`` as a third-party ioda task plugin.

The user drives the shoulder (action axis 0), a SAC policy trained on both joints drives
the elbow. The package ships the policy (``policies/sac.zip``) and the history D the user
watched (``histories/watched.npz``). Installing it registers the task ``reacher`` through
the ``ioda`` entry-point group; registering imports nothing heavy: the task's module,
MuJoCo and the policy are loaded only when a run sets the task up.
"""

from __future__ import annotations

from pathlib import Path

from ioda import hookimpl

PACKAGE_DIR = Path(__file__).resolve().parent
POLICY = PACKAGE_DIR / "policies" / "sac.zip"
"""The shipped SAC policy (stable-baselines3 zip), trained on both joints."""
HISTORY = PACKAGE_DIR / "histories" / "watched.npz"
"""The shipped history D: rollouts of the policy on both joints."""


@hookimpl
def register_tasks():
    from ioda_reacher.task import Reacher

    return [Reacher]


__all__ = ["HISTORY", "POLICY", "register_tasks"]
