"""The pour task plugin: the paper's flower-watering study, one trial per episode.

The user drives the wrist roll (action axis 3), the controller the cup's x, y, z.
Conditions: ``rl`` (the carry policy, unaltered), ``stop`` (the robot holds still while
beads leave the cup, see [SpillWatch][ioda.tasks.pour.stop.SpillWatch]) and ``ioda``.
As in the study, a trial ends when the robot reaches its goal or after 60 s of simulated
time (1200 steps of 0.05 s); the beads then get ``settle_s`` seconds, the robot still, to
land before the bins are weighed.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ioda.core.episode import Episode
from ioda.core.expectation import UserExpectation
from ioda.core.inputs import load_history, require_file
from ioda.core.partition import Partition
from ioda.core.policy_files import load_sac_actor
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.validation import IODAError
from ioda.tasks.pour.model import BIN_TARGET_G, BIN_X

log = logging.getLogger("ioda.bench")
PARTITION = Partition(user_axes=[3], action_dim=4)  # the user drives the roll rate
ROLL, ROLL_RATE = 3, 7  # the wrist entries of the observation (rad, rate / MAX_ROLL_RATE)
STILL_SPEED = 0.02  # m/s: below this the cup counts as standing still
TIPS = ("alternate", 1, -1)


def user_effect(w: np.ndarray, s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """W's user part: the roll moves by the command's rate for one step; the rate is the command."""
    from ioda.tasks.pour.env import CONTROL_DT, MAX_ROLL_RATE

    command = float(np.clip(u[0], -1.0, 1.0))
    w[ROLL] = s[ROLL] + command * MAX_ROLL_RATE * CONTROL_DT
    w[ROLL_RATE] = s[ROLL_RATE] + (command - s[ROLL_RATE])
    return w


@dataclass
class PourSetup(TaskSetup):
    """A pour run: the shared parts, the bed carry's timing and the trial's settling time."""

    crossing_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    settle_s: float = 0.5


class Pour(Task):
    """Carry a cup of beads over five bins on scales while the user pours (paper, Figs. 4-6).

    Config (``task.*``): ``n_beads``, ``max_steps``, ``bin_x``, ``settle_s``,
    ``stop_hold_steps``, ``policy`` and ``history`` (files; null = shipped),
    ``history_rollouts``.
    """

    name: ClassVar[str] = "pour"
    main_metric: ClassVar[str] = "pour_error"
    lower_is_better: ClassVar[bool] = True
    time_metric: ClassVar[str] = "time_on_task"
    default_user: ClassVar[str] = "expectation"
    conf_dir: ClassVar[Path] = Path(__file__).parent / "conf"
    columns: ClassVar[dict[str, str]] = {
        "pour_error": "the paper's phi = sum over bins of max(68 g - b_i, 0), in g",
        "bin_1_g .. bin_N_g": "beads (g) in each bin after settling",
        "time_on_task": "seconds until the goal or the time limit",
        "reached_goal": "the robot reached its goal",
        "beads_lost": "beads neither in the cup nor in a bin",
        "beads_in_cup": "beads left in the cup",
        "still_time": "seconds the cup stood still",
        "error": "the simulation's divergence message, if any",
        "tip": "which way the user tipped the cup (+1: mouth toward -y)",
    }

    def setup(self, cfg) -> PourSetup:
        from ioda.tasks.pour import CARRY_POLICY
        from ioda.tasks.pour.history import CARRY_HISTORY, HISTORY_COMMAND, bed_carry
        from ioda.tasks.pour.stop import SpillWatch

        env = self._env(cfg)
        command = HISTORY_COMMAND.format(path=cfg.history or CARRY_HISTORY)
        history = load_history(cfg.history, CARRY_HISTORY, command, cfg.history_rollouts)
        obs_dim = env.observation_space.shape[0]
        if history.dim != obs_dim:
            raise IODAError(f"history states have dimension {history.dim}, but pour observations "
                            f"have {obs_dim}")
        bin_x = env.unwrapped.layout.bin_x
        times = bed_carry(cfg.history or CARRY_HISTORY, history).crossing_times(bin_x)
        if not np.isfinite(times).all():
            missed = [x for x, t in zip(bin_x, times, strict=True) if not np.isfinite(t)]
            raise IODAError(f"the bed carry in the history never reaches bin(s) at x={missed}; the "
                            "expectation user cannot time its pours (check task.bin_x)")
        policy_file = require_file(cfg.policy, CARRY_POLICY, "policy",
                                   f"python -m ioda.tasks.pour.train --out {cfg.policy or CARRY_POLICY}")
        policy = load_sac_actor(policy_file)  # never unpickles: the zip is untrusted
        hold = cfg.get("stop_hold_steps", 2)
        if isinstance(hold, bool) or not isinstance(hold, int) or hold < 1:
            raise IODAError(f"task.stop_hold_steps={hold!r} must be a positive integer")
        return PourSetup(env=env, policy=policy, history=history, partition=PARTITION,
                         max_steps=int(cfg.max_steps), failure=SpillWatch(env, hold),
                         expectation=UserExpectation(history, user_effect),
                         crossing_times=times, settle_s=float(cfg.settle_s))

    @staticmethod
    def _env(cfg):
        """The study's env: the bed carry with ``task.n_beads`` beads over ``task.bin_x``."""
        from ioda.tasks.pour.env import CONTROL_DT, PourEnv

        n_beads, max_steps = cfg.n_beads, cfg.max_steps
        if isinstance(n_beads, bool) or not isinstance(n_beads, int) or n_beads < 0:
            raise IODAError(f"task.n_beads={n_beads!r} must be an integer >= 0")
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise IODAError(f"task.max_steps={max_steps!r} must be a positive integer")
        bin_x = BIN_X if cfg.get("bin_x") is None else tuple(float(x) for x in cfg.bin_x)
        settle = round(float(cfg.settle_s) / CONTROL_DT)
        try:
            env = PourEnv(n_beads=n_beads, task="bed", max_steps=max_steps + settle + 1, bin_x=bin_x)
        except IODAError as exc:
            raise IODAError(f"task.n_beads={n_beads}, task.bin_x={list(bin_x)}: {exc}") from exc
        capacity = n_beads * env.unwrapped.layout.bead_mass * 1000
        n_bins = env.unwrapped.n_bins
        if capacity < n_bins * BIN_TARGET_G:
            log.warning("task.n_beads=%d holds %.0f g, less than %d bins x %.0f g: the pour error "
                        "cannot fall below %.0f g", n_beads, capacity, n_bins, BIN_TARGET_G,
                        n_bins * BIN_TARGET_G - capacity)
        return env

    def trial(self, setup: PourSetup, make_user: Callable[..., Any], rng: np.random.Generator,
              *, seed: int, episode: int) -> Trial:
        from ioda.tasks.pour.users import ExpectationUser

        tip = make_user.keywords.get("tip", "alternate")
        if tip not in TIPS:
            raise IODAError(f"user.tip={tip!r} is unknown; use one of {', '.join(map(str, TIPS))}")
        if tip == "alternate":  # counterbalanced over seeds and episodes
            tip = 1.0 if (seed + episode) % 2 == 0 else -1.0
        per_trial: dict[str, Any] = {"tip": float(tip), "rng": rng}
        if issubclass(make_user.func, ExpectationUser):
            per_trial["crossing_times"] = setup.crossing_times
        else:
            layout = setup.env.unwrapped.layout
            per_trial.update(bin_x=layout.bin_x, bin_half=layout.bin_half_size[0])
        try:
            user = make_user(**per_trial)
        except TypeError as exc:
            raise IODAError(f"user {make_user.func.__name__}: {exc}") from exc
        return Trial(user=user, reset_seed=int(rng.integers(2**31)),
                     succeeded=lambda obs, info: bool(info["is_success"]))

    def results(self, setup: PourSetup, trial: Trial, episode: Episode) -> dict[str, Any]:
        from ioda.tasks.pour.env import CONTROL_DT, pour_error

        last = episode.infos[-1]
        if not episode.error:
            last = _settle(setup.env, setup.settle_s) or last
        masses = np.asarray(last["bin_mass_g"], dtype=np.float64)
        cups = np.array([info["cup_pos"] for info in episode.infos], dtype=np.float64)
        speed = np.linalg.norm(np.diff(cups, axis=0), axis=1) / CONTROL_DT
        result: dict[str, Any] = {"pour_error": pour_error(masses, BIN_TARGET_G)}
        result.update({f"bin_{i + 1}_g": float(m) for i, m in enumerate(masses)})
        result.update({
            "time_on_task": episode.steps * CONTROL_DT,
            "reached_goal": episode.success,
            "beads_lost": int(last["beads_lost"]),
            "beads_in_cup": int(last["beads_in_cup"]),
            "still_time": float(np.sum(speed < STILL_SPEED) * CONTROL_DT),
            "error": episode.error,
            "tip": trial.user.tip,
            "trajectory": cups.astype(np.float32),
            "speed": speed.astype(np.float32),
            "roll_deg": np.array([info["roll_deg"] for info in episode.infos], dtype=np.float32),
            "stopped": episode.stopped.copy(),
        })
        return result

    def report_figures(self, frame, root: Path, out_dir: Path) -> list[Path]:
        from ioda.tasks.pour.figures import report_figures

        return list(report_figures(frame, root, out_dir) or [])


def _settle(env, settle_s: float) -> dict[str, Any] | None:
    """Hold the robot and the wrist still for ``settle_s`` seconds; the last info, if any."""
    from ioda.tasks.pour.env import CONTROL_DT

    info = None
    for _ in range(round(settle_s / CONTROL_DT)):
        _, _, _, _, step_info = env.step(np.zeros(4, dtype=np.float32))
        if "error" in step_info:
            return info
        info = step_info
    return info
