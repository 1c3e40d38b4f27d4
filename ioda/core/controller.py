"""Partitioned control: the user drives some axes, the policy the rest, under a condition."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.partition import Partition
from ioda.core.step import IODA

Policy = Callable[[np.ndarray], np.ndarray]
CONDITIONS = ("rl", "stop", "ioda")


class EpisodePredicate:
    """A failure predicate with per-episode state: ``reset()`` at each episode's start.

    Subclass it when the STOP condition's predicate remembers earlier steps; the
    controller resets it whenever the env is reset through [ioda.PartitionedControl][].
    """

    def reset(self) -> None:
        """Forget the last episode."""

    def __call__(self, obs) -> bool:
        raise NotImplementedError


def sb3_policy(model) -> Policy:
    """Adapt a stable-baselines3 model to an ``obs -> action`` callable (deterministic)."""
    return lambda obs: model.predict(obs, deterministic=True)[0]


class Controller:
    """Combine the user's command with the policy's action under one condition.

    Conditions:
        ``rl``: the policy sees the real state, unaltered.
        ``stop``: as ``rl``, but the robot axes are held at zero while ``failure(obs)`` holds.
        ``ioda``: the policy sees the state IODA imagines (Algorithm 1).

    Args:
        policy: any ``obs -> action`` callable returning a full action vector.
        partition: which axes the user and the robot drive.
        condition: one of ``rl``, ``stop``, ``ioda``.
        ioda: the IODA step, required for ``ioda``.
        failure: ``obs -> bool`` task failure predicate, required for ``stop``.
        monitor: under ``rl`` or ``stop``, an IODA step that only watches: its score and
            flags are the info's ``score`` and ``ood``, and the policy still sees the real
            state (how [ioda.core.lead_time][] measures a monitor on the unaltered policy).
    """

    def __init__(self, policy: Policy, partition: Partition, condition: str = "ioda",
                 ioda: IODA | None = None, failure: Callable[[np.ndarray], bool] | None = None,
                 *, monitor: IODA | None = None):
        if condition not in CONDITIONS:
            raise IODAError(f"unknown condition {condition!r}; available: {', '.join(CONDITIONS)}")
        if condition == "ioda" and ioda is None:
            raise IODAError("condition 'ioda' needs an IODA step (ioda=...)")
        if condition == "stop" and failure is None:
            raise IODAError("condition 'stop' needs a failure predicate (failure=obs -> bool)")
        if monitor is not None and condition == "ioda":
            raise IODAError("a monitor only watches under 'rl' or 'stop'; under 'ioda' the "
                            "step itself flags (ioda=...)")
        self.policy, self.partition, self.condition = policy, partition, condition
        self.ioda, self.failure, self.monitor = ioda, failure, monitor

    def reset(self) -> None:
        """Start an episode: reset the IODA step and the monitor (their search's tracker, a
        stateful detector's window, the time of time-varying thresholds) and the failure
        predicate when it keeps per-episode state."""
        for step in (self.ioda, self.monitor):
            if step is not None:
                step.reset()
        if isinstance(self.failure, EpisodePredicate):
            self.failure.reset()

    def act(self, obs, user_action) -> tuple[np.ndarray, dict[str, Any]]:
        """The full action for the real observation ``obs`` and the user's command.

        Returns the action and an info dict: ``ood`` (bool), ``score`` (the detector's
        score of the real state; None without a detector, so that two infos compare
        equal), ``policy_obs`` (what the policy saw), ``distance`` from the real state to
        it (0 when it is the real state), ``index`` of the imagined state in D (-1 when
        none), ``stopped``, and ``ioda_seconds`` (time the IODA step took).
        """
        obs = np.asarray(obs)
        if obs.ndim != 1:
            raise IODAError(f"the controller acts on one observation of shape (d,), got shape "
                            f"{obs.shape}; step a batch one row at a time")
        info: dict[str, Any] = {"ood": False, "score": None, "policy_obs": obs,
                                "distance": 0.0, "index": -1, "stopped": False,
                                "ioda_seconds": 0.0}
        if self.condition == "ioda":
            t0 = time.perf_counter()
            imagined, ood, extra = self.ioda.imagine(obs)
            info["ioda_seconds"] = time.perf_counter() - t0
            info["score"] = float(extra["score"][0])
            if ood[0]:
                # A float observation keeps its dtype; an integer one would round the
                # imagined state, so the policy gets it as float64.
                dtype = obs.dtype if obs.dtype.kind == "f" else np.float64
                info.update(ood=True, distance=float(extra["distance"][0]),
                            index=int(extra["index"][0]),
                            policy_obs=imagined[0].astype(dtype, copy=False))
        elif self.monitor is not None:  # watch only: the policy keeps the real state
            t0 = time.perf_counter()
            _, ood, extra = self.monitor.imagine(obs)
            info.update(ioda_seconds=time.perf_counter() - t0, score=float(extra["score"][0]),
                        ood=bool(ood[0]))
        # Uncast: compose refuses a bool, string or non-finite output, naming the policy.
        output = self.policy(info["policy_obs"])
        try:
            robot_action = np.asarray(output)
        except (ValueError, TypeError, RuntimeError) as exc:  # a ragged list; a tensor that requires grad
            raise IODAError(f"the policy's output is not an action array ({type(output).__name__}: "
                            f"{exc}); return {self.partition.action_dim} numbers, e.g. a numpy array "
                            "(a torch tensor: .detach().numpy())") from exc
        if self.condition == "stop" and self.failure(obs):
            robot_action = np.zeros(robot_action.shape)
            info["stopped"] = True
        return self.partition.compose(user_action, robot_action), info
