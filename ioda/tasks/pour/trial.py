"""One trial of the flower-watering study under partitioned control, and its metrics.

The user drives the wrist roll (action axis 3), the controller the cup's x, y, z. As in
the study, a trial ends when the robot reaches its goal or after 60 s of simulated time
(1200 steps of 0.05 s). The beads then get ``settle_s`` seconds, with the robot still, to
land before the bins are weighed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ioda.core.controller import Controller
from ioda.tasks.pour.env import CONTROL_DT, pour_error
from ioda.tasks.pour.expectation import UserExpectation
from ioda.tasks.pour.model import BIN_TARGET_G
from ioda.tasks.pour.users import PourUser

STILL_SPEED = 0.02  # m/s: below this the cup counts as standing still


class SpillWatch:
    """The STOP condition's failure predicate: are beads leaving the cup?

    Beads leave a pouring cup in bursts, so the predicate holds from the step in which the
    count of beads in the cup fell until ``hold_steps`` steps without a fall have passed.
    It reads the bead count from the env (the observation holds no bead state) and updates
    at most once per simulated step, however often it is asked.

    Args:
        env: the pour env (wrapped or not).
        hold_steps: steps without a bead leaving after which the robot may move again.
    """

    def __init__(self, env, hold_steps: int = 2):
        if not isinstance(hold_steps, int | np.integer) or hold_steps < 1:
            raise ValueError(f"hold_steps must be a positive integer, got {hold_steps!r}")
        self.env, self.hold_steps = env.unwrapped, int(hold_steps)
        self.reset()

    def reset(self) -> None:
        """Start watching a freshly reset env."""
        self._time = None
        self._count = int(self.env.beads_in_cup_mask().sum())
        self._quiet = self.hold_steps  # steps since beads last left the cup
        self.spilling = False

    def __call__(self, obs=None) -> bool:
        """Whether beads are (or were within ``hold_steps`` steps) leaving the cup."""
        now = float(self.env.data.time)
        if now != self._time:
            self._time = now
            count = int(self.env.beads_in_cup_mask().sum())
            self._quiet = 0 if count < self._count else self._quiet + 1
            self._count = count
            self.spilling = self._quiet < self.hold_steps
        return self.spilling


def still_runs(speed: np.ndarray, threshold: float = STILL_SPEED) -> np.ndarray:
    """For each step, how long (s) the still spell it belongs to lasts (0 while moving)."""
    still = np.asarray(speed) < threshold
    out = np.zeros(len(still))
    start = None
    for k, s in enumerate([*still, False]):
        if s and start is None:
            start = k
        elif not s and start is not None:
            out[start:k] = (k - start) * CONTROL_DT
            start = None
    return out


def run_trial(env, controller: Controller, user: PourUser, max_steps: int = 1200, *,
              seed: int | None = None, expectation: UserExpectation | None = None,
              spill_watch: SpillWatch | None = None, settle_s: float = 0.5,
              target_g: float = BIN_TARGET_G) -> dict[str, Any]:
    """Run one trial: the user rolls the wrist while the controller carries the cup.

    Args:
        env: a :class:`PourEnv` (wrapped or not) with ``task="bed"``; reset here.
        controller: the partitioned controller of one condition.
        user: the simulated user; reset here.
        max_steps: the trial's step budget (1200 = the study's 60 s).
        seed: seed of the env's reset (the beads' initial jitter).
        expectation: the user's expectation W, for ``expectation_deviation`` (NaN without).
        spill_watch: the STOP predicate the controller uses, reset here with the env.
        settle_s: seconds the beads get to land after the trial, the robot still.
        target_g: each bin's share, w in the pour error.

    Returns:
        Scalars ``pour_error`` (g), ``bin_1_g`` .. ``bin_N_g``, ``time_on_task`` (s),
        ``reached_goal``, ``beads_lost``, ``beads_in_cup``, ``still_time`` (s),
        ``ood_fraction``, ``stopped_fraction``, ``ioda_ms_per_step``,
        ``expectation_deviation``, ``steps`` and ``error`` ("" or the divergence message),
        and arrays ``trajectory`` (cup x, y, z per step, ``(steps + 1, 3)``), ``speed``
        (m/s, ``(steps,)``), ``roll_deg`` ``(steps + 1,)``, ``ood`` and ``stopped``
        ``(steps,)`` flags.
    """
    if not isinstance(max_steps, int | np.integer) or max_steps < 1:
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    obs, info = env.reset(seed=seed)
    user.reset()
    if spill_watch is not None:
        spill_watch.reset()
    cups, rolls, speeds = [info["cup_pos"]], [info["roll_deg"]], []
    ood, stopped, ioda_s, deviations = [], [], [], []
    error, reached = "", False
    last_good = info
    for _ in range(max_steps):
        u = user.act(obs, info)
        action, cinfo = controller.act(obs, u)
        ioda_s.append(cinfo["ioda_seconds"])
        action = np.clip(action, -1.0, 1.0).astype(np.float32)
        next_obs, _, terminated, truncated, info = env.step(action)
        if "error" in info:
            error = str(info["error"])
            break
        if expectation is not None:
            deviations.append(expectation.deviation(obs, u, next_obs))
        ood.append(cinfo["ood"])
        stopped.append(cinfo["stopped"])
        speeds.append(float(np.linalg.norm(info["cup_pos"] - cups[-1])) / CONTROL_DT)
        cups.append(info["cup_pos"])
        rolls.append(info["roll_deg"])
        obs, last_good = next_obs, info
        if info["is_success"]:
            reached = True
            break
        if terminated or truncated:
            break
    steps = len(ood)
    if not error:
        last_good = _settle(env, settle_s) or last_good
    masses = np.asarray(last_good["bin_mass_g"], dtype=np.float64)
    speed = np.array(speeds)
    result: dict[str, Any] = {"pour_error": pour_error(masses, target_g)}
    result.update({f"bin_{i + 1}_g": float(m) for i, m in enumerate(masses)})
    result.update({
        "time_on_task": steps * CONTROL_DT,
        "reached_goal": reached,
        "beads_lost": int(last_good["beads_lost"]),
        "beads_in_cup": int(last_good["beads_in_cup"]),
        "still_time": float(np.sum(speed < STILL_SPEED) * CONTROL_DT),
        "ood_fraction": float(np.mean(ood)) if ood else float("nan"),
        "stopped_fraction": float(np.mean(stopped)) if stopped else float("nan"),
        "ioda_ms_per_step": float(np.mean(ioda_s) * 1e3) if ioda_s else 0.0,
        "expectation_deviation": float(np.mean(deviations)) if deviations else float("nan"),
        "steps": steps,
        "error": error,
        "trajectory": np.array(cups, dtype=np.float32),
        "speed": speed.astype(np.float32),
        "roll_deg": np.array(rolls, dtype=np.float32),
        "ood": np.array(ood, dtype=bool),
        "stopped": np.array(stopped, dtype=bool),
    })
    return result


def _settle(env, settle_s: float) -> dict[str, Any] | None:
    """Hold the robot and the wrist still for ``settle_s`` seconds; the last info, if any."""
    info = None
    for _ in range(round(settle_s / CONTROL_DT)):
        _, _, _, _, step_info = env.step(np.zeros(4, dtype=np.float32))
        if "error" in step_info:
            return info
        info = step_info
    return info
