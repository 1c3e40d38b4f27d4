"""The pour task inside ``ioda-bench``: the paper's flower-watering study, one trial per episode.

Conditions (:mod:`ioda.core.controller`): ``rl`` (the carry policy, unaltered), ``stop`` (the
robot holds its place along the path while beads leave the cup, see
:class:`~ioda.tasks.pour.trial.SpillWatch`) and ``ioda`` (the policy sees the state IODA
imagines, with the detector, metric and search the config names). Users: ``expectation``
(plans from the familiar bed carry), ``reactive`` (watches cup and scales) and ``auto``
(= ``expectation``), see :mod:`ioda.tasks.pour.users`.

Everything that can fail on bad input fails in :func:`prepare`, before the first trial.
"""

from __future__ import annotations

import inspect
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ioda.bench.configs import build_step
from ioda.bench.inputs import load_history, require_file
from ioda.core.controller import CONDITIONS, Controller, sb3_policy
from ioda.core.history import History
from ioda.core.partition import Partition
from ioda.core.step import IODA
from ioda.core.validation import IODAError
from ioda.tasks.pour import CARRY_POLICY
from ioda.tasks.pour.env import CONTROL_DT, PourEnv
from ioda.tasks.pour.expectation import UserExpectation
from ioda.tasks.pour.history import CARRY_HISTORY, HISTORY_COMMAND, bed_carry
from ioda.tasks.pour.model import BIN_TARGET_G, BIN_X
from ioda.tasks.pour.train import load_carry_policy
from ioda.tasks.pour.trial import SpillWatch
from ioda.tasks.pour.trial import run_trial as run_pour_trial
from ioda.tasks.pour.users import ExpectationUser, PourUser, ReactiveUser

log = logging.getLogger("ioda.bench")
USERS = {"auto": ExpectationUser, "expectation": ExpectationUser, "reactive": ReactiveUser}
PARTITION = Partition(user_axes=[3], action_dim=4)  # the user drives the roll rate
COMMON_USER_KEYS = ("name", "noise", "lag_steps", "tip")  # handled here, not by the user class
TIPS = ("alternate", 1, -1)


@dataclass
class Context:
    """What every trial of one job shares."""

    env: PourEnv  # possibly wrapped
    policy: Any
    history: History
    step: IODA | None
    expectation: UserExpectation
    crossing_times: np.ndarray
    watch: SpillWatch


def make_env(cfg: DictConfig) -> PourEnv:
    """The study's env: the bed carry with ``task.n_beads`` beads over ``task.bin_x``."""
    n_beads, max_steps = cfg.task.n_beads, cfg.task.max_steps
    if not isinstance(n_beads, int) or n_beads < 0:
        raise IODAError(f"task.n_beads={n_beads!r} must be an integer >= 0")
    if not isinstance(max_steps, int) or max_steps < 1:
        raise IODAError(f"task.max_steps={max_steps!r} must be a positive integer")
    bin_x = BIN_X if cfg.task.get("bin_x") is None else tuple(float(x) for x in cfg.task.bin_x)
    settle = round(float(cfg.task.settle_s) / CONTROL_DT)
    try:
        env = PourEnv(n_beads=n_beads, task="bed", max_steps=max_steps + settle + 1, bin_x=bin_x)
    except ValueError as exc:
        raise IODAError(f"task.n_beads={n_beads}, task.bin_x={list(bin_x)}: {exc}") from exc
    capacity = n_beads * env.unwrapped.layout.bead_mass * 1000
    n_bins = env.unwrapped.n_bins
    if capacity < n_bins * BIN_TARGET_G:
        log.warning("task.n_beads=%d holds %.0f g, less than %d bins x %.0f g: the pour error "
                    "cannot fall below %.0f g", n_beads, capacity, n_bins, BIN_TARGET_G,
                    n_bins * BIN_TARGET_G - capacity)
    return env


def load_task_history(cfg: DictConfig) -> History:
    """The history D, limited to its first ``task.history_rollouts`` episodes when set."""
    command = HISTORY_COMMAND.format(path=cfg.task.history or CARRY_HISTORY)
    return load_history(cfg.task.history, CARRY_HISTORY, command, cfg.task.history_rollouts)


def user_kwargs(cfg: DictConfig) -> dict[str, Any]:
    """The user class's own keyword arguments from ``cfg.user`` (not name, noise, lag, tip)."""
    node = OmegaConf.to_container(cfg.user, resolve=True)
    return {k: v for k, v in node.items() if k not in COMMON_USER_KEYS}


def _tip(cfg: DictConfig, episode: int) -> float:
    """Which way the user tips the cup: fixed, or alternating over seeds (counterbalanced)."""
    tip = cfg.user.get("tip", "alternate")
    if tip == "alternate":
        return 1.0 if (int(cfg.seed) + episode) % 2 == 0 else -1.0
    return float(tip)


def make_user(ctx: Context, cfg: DictConfig, episode: int, rng: np.random.Generator) -> PourUser:
    """The simulated user of ``cfg.user`` for one trial."""
    cls = USERS[cfg.user.name]
    common = {"noise": float(cfg.user.get("noise", 0.0)),
              "reaction_delay": int(cfg.user.get("lag_steps", 0)),
              "tip": _tip(cfg, episode), "rng": rng}
    kwargs = user_kwargs(cfg)
    if cls is ExpectationUser:
        return ExpectationUser(ctx.crossing_times, **kwargs, **common)
    layout = ctx.env.unwrapped.layout
    return ReactiveUser(bin_x=layout.bin_x, bin_half=layout.bin_half_size[0], **kwargs, **common)


def _check_user(cfg: DictConfig) -> None:
    name = cfg.user.name
    if name not in USERS:
        raise IODAError(f"pour has no user {name!r}; available: {', '.join(USERS)}")
    tip = cfg.user.get("tip", "alternate")
    if tip not in TIPS:
        raise IODAError(f"user.tip={tip!r} is unknown; use one of {', '.join(map(str, TIPS))}")
    accepted = set(inspect.signature(USERS[name]).parameters) - {
        "crossing_times", "bin_x", "bin_half", "noise", "reaction_delay", "tip", "rng"}
    unknown = sorted(set(user_kwargs(cfg)) - accepted)
    if unknown:
        raise IODAError(f"user {name!r} takes no option(s) {unknown}; accepted: "
                        f"{', '.join(sorted(accepted))}, plus noise, lag_steps, tip")


def prepare(cfg: DictConfig) -> Context:
    """Check the config and load the env, the policy, the history and the IODA step."""
    if cfg.condition.name not in CONDITIONS:
        raise IODAError(f"unknown condition {cfg.condition.name!r}; available: {', '.join(CONDITIONS)}")
    _check_user(cfg)
    env = make_env(cfg)
    history = load_task_history(cfg)
    obs_dim = env.observation_space.shape[0]
    if history.dim != obs_dim:
        raise IODAError(f"history states have dimension {history.dim}, but pour observations "
                        f"have {obs_dim}")
    bin_x = env.unwrapped.layout.bin_x
    times = bed_carry(cfg.task.history or CARRY_HISTORY, history).crossing_times(bin_x)
    if not np.isfinite(times).all():
        missed = [x for x, t in zip(bin_x, times, strict=True) if not np.isfinite(t)]
        raise IODAError(f"the bed carry in the history never reaches bin(s) at x={missed}; the "
                        "expectation user cannot time its pours (check task.bin_x)")
    policy_file = require_file(cfg.task.policy, CARRY_POLICY, "policy",
                                f"python -m ioda.tasks.pour.train --out {cfg.task.policy or CARRY_POLICY}")
    policy = sb3_policy(load_carry_policy(policy_file))
    step = build_step(cfg, history)
    hold = cfg.task.get("stop_hold_steps", 2)
    if not isinstance(hold, int) or hold < 1:
        raise IODAError(f"task.stop_hold_steps={hold!r} must be a positive integer")
    ctx = Context(env, policy, history, step, UserExpectation(history), times,
                  SpillWatch(env, hold))
    try:  # fail on bad user options now, not in the first trial
        make_user(ctx, cfg, 0, np.random.default_rng(0))
    except (TypeError, ValueError) as exc:
        raise IODAError(f"user {cfg.user.name!r}: {exc}") from exc
    return ctx


def run_trial(ctx: Context, cfg: DictConfig, episode: int) -> dict[str, Any]:
    """One seeded trial of the study: fresh bead jitter, the user, the condition."""
    rng = np.random.default_rng([int(cfg.seed), episode])
    user = make_user(ctx, cfg, episode, rng)
    controller = Controller(ctx.policy, PARTITION, cfg.condition.name, ioda=ctx.step,
                            failure=ctx.watch)
    result = run_pour_trial(ctx.env, controller, user, int(cfg.task.max_steps),
                            seed=int(rng.integers(2**31)), expectation=ctx.expectation,
                            spill_watch=ctx.watch, settle_s=float(cfg.task.settle_s))
    result["tip"] = user.tip
    return result
