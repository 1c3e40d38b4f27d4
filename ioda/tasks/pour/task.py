"""The pour task plugin: the paper's flower-watering study, one trial per episode.

The user drives the wrist roll (action axis 3), the controller the cup's x, y, z.
Conditions: ``rl`` (the carry policy, unaltered), ``stop`` (the robot holds still while
beads leave the cup, see [SpillWatch][ioda.tasks.pour.stop.SpillWatch]) and ``ioda``.
As in the study, a trial ends when the robot reaches its goal or after 60 s of simulated
time (1200 steps of 0.05 s); the beads then get ``settle_s`` seconds, the robot still, to
land before the bins are weighed.

``task.policy_seed`` picks one of the shipped carry policies (training seeds) and the
history D made from it. D keeps the study's two notions apart: the carries the user
watched (``watched_episodes`` of the file: the bed carry and two more, the study's three
locations) and the optimal rollouts the OOD detector and IODA's projection are fitted on
(all of D). The user's expected next state W is built from the watched carries
(``task.expectation=watched``) or from all of D (``all``).

``task.level`` is the severity: the largest roll the user drives (``LEVELS``).
``task.carry=watched`` replaces the policy by a replay of the watched bed carry (see
[WatchedCarry][ioda.tasks.pour.replay.WatchedCarry]): the carry the user expects.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ioda.core.episode import Episode
from ioda.core.errors import IODAError
from ioda.core.expectation import UserExpectation
from ioda.core.inputs import load_history, require_file
from ioda.core.partition import Partition
from ioda.core.policy_files import load_sac_actor
from ioda.core.sac_critic import load_sac_critic
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.validation import check_int
from ioda.tasks.pour.model import BIN_TARGET_G, BIN_X

log = logging.getLogger("ioda.bench")
PARTITION = Partition(user_axes=[3], action_dim=4)  # the user drives the roll rate
ROLL, ROLL_RATE = 3, 7  # the wrist entries of the observation (rad, rate / MAX_ROLL_RATE)
STILL_SPEED = 0.01  # m/s: below this the cup counts as standing still
TIPS = ("alternate", 1, -1)
LEVELS: dict[str, float | None] = {"study": None, "tilt10": 10.0, "tilt25": 25.0,
                                   "tilt45": 45.0, "tilt70": 70.0, "tilt90": 90.0,
                                   "tilt110": 110.0}
"""Severity levels: the largest roll (deg) the user drives; ``study``: as far as it needs.
D's carries roll by 3-10 deg at most, so ``tilt10`` stays near D and beads start to flow
near 80 deg."""
EXPECTATION_FROM = ("watched", "all")
CARRIES = ("policy", "watched")


def user_effect(w: np.ndarray, s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """W's user part: the roll moves by the command's rate for one step; the rate is the command."""
    from ioda.tasks.pour.env import CONTROL_DT, MAX_ROLL_RATE

    command = float(np.clip(u[0], -1.0, 1.0))
    w[ROLL] = s[ROLL] + command * MAX_ROLL_RATE * CONTROL_DT
    w[ROLL_RATE] = s[ROLL_RATE] + (command - s[ROLL_RATE])
    return w


@dataclass
class PourSetup(TaskSetup):
    """A pour run: the shared parts, the watched bed carry, the level and the oracles' inputs.

    Attributes:
        carry: the bed carry the user watched (cup positions over time).
        settle_s: seconds the beads get to land after the trial.
        policy_seed: training seed of the carry policy (-1 for a policy given by file).
        max_roll_deg: the level's largest roll the user drives (None: no limit).
        history_max_roll: the largest roll magnitude in D (rad), for the tilt oracle.
        behaviour: the behavioural oracle of the SAC carry policy (also under
            ``task.carry=watched``); None without one.
    """

    carry: Any = None
    settle_s: float = 0.5
    policy_seed: int = -1
    max_roll_deg: float | None = None
    history_max_roll: float = float("inf")
    behaviour: Any = None
    crossing_times: np.ndarray = field(default_factory=lambda: np.zeros(0))


class Pour(Task):
    """Carry a cup of beads over five bins on scales while the user pours (paper, Figs. 4-6).

    Config (``task.*``): ``n_beads``, ``max_steps``, ``bin_x``, ``settle_s``,
    ``stop_hold_steps``, ``policy_seed``, ``policy`` and ``history`` (files; null = the
    seed's shipped ones), ``history_rollouts``, ``expectation``, ``level``, ``carry``,
    ``oracle_tol``.
    """

    name: ClassVar[str] = "pour"
    main_metric: ClassVar[str] = "pour_error"
    lower_is_better: ClassVar[bool] = True
    time_metric: ClassVar[str] = "time_on_task"
    settings: ClassVar[tuple[str, ...]] = ("level",)
    default_user: ClassVar[str] = "expectation"
    conf_dir: ClassVar[Path] = Path(__file__).parent / "conf"
    columns: ClassVar[dict[str, str]] = {
        "pour_error": "the paper's phi = sum over bins of max(68 g - b_i, 0), in g",
        "bin_*_g": "beads (g) in each bin after settling (bin_1_g .. bin_N_g)",
        "time_on_task": "seconds until the goal or the time limit",
        "reached_goal": "the robot reached its goal",
        "beads_lost": "beads neither in the cup nor in a bin",
        "beads_in_cup": "beads left in the cup",
        "still_time": "seconds the cup stood still",
        "flowers_watered": "bins with at least half their share (34 g)",
        "top_two_share": "fraction of the binned beads in the two fullest bins (0.4: even)",
        "away_m": "farthest the cup got from the bed's line away from the user (+y), m",
        "phase_deviation_m": "mean distance to the watched carry's cup at the same time, m",
        "path_deviation_m": "mean distance to the watched carry's path, m",
        "tilted_fraction": "steps with the cup tilted beyond anything in D (oracle)",
        "behaviour_fraction": "steps where the policy's x/y/z command differs from D's in the same "
                              "robot situation (oracle)",
        "tpr_tilted": "IODA's flags' true-positive rate against the tilt oracle (NaN: no such step)",
        "fpr_tilted": "IODA's flags' false-positive rate against the tilt oracle (NaN: no such step)",
        "tpr_behaviour": "IODA's flags' true-positive rate against the behavioural oracle",
        "fpr_behaviour": "IODA's flags' false-positive rate against the behavioural oracle",
        "intervention_cost": "of the steps IODA projected, the share where the unaltered policy was "
                             "right (the behavioural oracle: its x/y/z command is D's in the same "
                             "robot situation); NaN: none projected",
        "imagined_bed_fraction": "of IODA's imagined states, the share from the watched bed carry",
        "imagined_start_fraction": "of IODA's imagined states, the share from a carry's first 20 steps",
        "policy_seed": "training seed of the carry policy (-1: a policy given by file)",
        "trial_cpu_s": "CPU seconds the trial took (before settling)",
        "trial_wall_s": "wall seconds the trial took (before settling)",
        "max_roll_deg": "the largest roll the cup reached, deg",
        "error": "the simulation's divergence message, if any",
        "tip": "which way the user tipped the cup (+1: mouth toward -y)",
        "failure_step": "the first step after which a bead was lost (spilled: in neither the "
                        "cup nor a bin), -1 if none; the failure that lead time counts back from",
    }

    def setup(self, cfg) -> PourSetup:
        from ioda.tasks.pour import history_path, policy_path
        from ioda.tasks.pour.history import HISTORY_COMMAND, bed_carry
        from ioda.tasks.pour.oracle import BehaviourOracle, max_roll
        from ioda.tasks.pour.stop import SpillWatch

        seed = cfg.get("policy_seed", 0)
        level = cfg.get("level", "study")
        if level not in LEVELS:
            raise IODAError(f"task.level={level!r} is unknown; use one of {', '.join(LEVELS)}")
        expectation_from = cfg.get("expectation", "watched")
        if expectation_from not in EXPECTATION_FROM:
            raise IODAError(f"task.expectation={expectation_from!r} is unknown; use one of "
                            f"{', '.join(EXPECTATION_FROM)}")
        carry_mode = cfg.get("carry", "policy")
        if carry_mode not in CARRIES:
            raise IODAError(f"task.carry={carry_mode!r} is unknown; use one of {', '.join(CARRIES)}")
        given = cfg.policy is not None
        default_policy = Path(cfg.policy) if given else policy_path(seed)
        default_history = Path(cfg.history) if cfg.history else history_path(seed)
        env = self._env(cfg)
        command = HISTORY_COMMAND.format(seed=seed, path=default_history)
        history = load_history(cfg.history, default_history, command, cfg.history_rollouts)
        obs_dim = env.observation_space.shape[0]
        if history.dim != obs_dim:
            raise IODAError(f"history states have dimension {history.dim}, but pour observations "
                            f"have {obs_dim}")
        carry = bed_carry(default_history, history)
        bin_x = env.unwrapped.layout.bin_x
        times = carry.crossing_times(bin_x)
        if not np.isfinite(times).all():
            missed = [x for x, t in zip(bin_x, times, strict=True) if not np.isfinite(t)]
            raise IODAError(f"the bed carry in the history never reaches bin(s) at x={missed}; the "
                            "expectation user cannot time its pours (check task.bin_x)")
        policy_file = require_file(cfg.policy, default_policy, "policy",
                                   f"python -m ioda.tasks.pour.train --seed {seed} --out "
                                   f"{default_policy}")
        policy = load_sac_actor(policy_file)  # never unpickles: the zip is untrusted
        hold = check_int("task.stop_hold_steps", cfg.get("stop_hold_steps", 2), low=1)
        watched = _watched(default_history, history) if expectation_from == "watched" else history
        robot = policy
        if carry_mode == "watched":
            from ioda.tasks.pour.replay import WatchedCarry

            robot = WatchedCarry(history, env)
        oracle = BehaviourOracle(history, policy, float(cfg.get("oracle_tol", 0.25)))
        return PourSetup(env=env, policy=robot, behaviour=oracle, history=history, partition=PARTITION,
                         max_steps=int(cfg.max_steps), failure=SpillWatch(env, hold),
                         expectation=UserExpectation(watched, user_effect), carry=carry,
                         crossing_times=times, settle_s=float(cfg.settle_s),
                         policy_seed=-1 if given else int(seed), max_roll_deg=LEVELS[level],
                         history_max_roll=max_roll(history),
                         load_critic=(functools.partial(load_sac_critic, policy_file)
                                      if carry_mode == "policy" else None))

    @staticmethod
    def _env(cfg):
        """The study's env: the bed carry with ``task.n_beads`` beads over ``task.bin_x``."""
        from ioda.tasks.pour.env import CONTROL_DT, PourEnv

        n_beads = check_int("task.n_beads", cfg.n_beads, low=0)
        max_steps = check_int("task.max_steps", cfg.max_steps, low=1)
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
        if setup.max_roll_deg is not None:
            per_trial["max_roll_deg"] = setup.max_roll_deg
        if issubclass(make_user.func, ExpectationUser):
            per_trial.update(crossing_times=setup.crossing_times, carry_t=setup.carry.times,
                             carry_x=setup.carry.cup[:, 0])
        else:
            layout = setup.env.unwrapped.layout
            per_trial.update(bin_x=layout.bin_x, bin_half=layout.bin_half_size[0],
                             bead_g=layout.bead_mass * 1000.0)
        try:
            user = make_user(**per_trial)
        except TypeError as exc:
            raise IODAError(f"user {make_user.func.__name__}: {exc}") from exc
        return Trial(user=user, reset_seed=int(rng.integers(2**31)),
                     succeeded=lambda obs, info: bool(info["is_success"]),
                     extras={"clock": (time.process_time(), time.perf_counter())})

    def results(self, setup: PourSetup, trial: Trial, episode: Episode) -> dict[str, Any]:
        from ioda.tasks.pour import measures, oracle
        from ioda.tasks.pour.env import CONTROL_DT, pour_error

        cpu0, wall0 = trial.extras.get("clock", (math.nan, math.nan))
        cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0
        last = episode.infos[-1]
        if not episode.error:
            last = _settle(setup.env, setup.settle_s) or last
        masses = np.asarray(last["bin_mass_g"], dtype=np.float64)
        cups = np.array([info["cup_pos"] for info in episode.infos], dtype=np.float64)
        speed = np.linalg.norm(np.diff(cups, axis=0), axis=1) / CONTROL_DT
        roll = np.array([info["roll_deg"] for info in episode.infos], dtype=np.float64)
        states = episode.observations[:-1]  # the state each step acted in
        no_label = np.zeros(len(states), dtype=bool)
        tilted = (oracle.tilted_beyond(states, setup.history_max_roll) if len(states) else no_label)
        changed = setup.behaviour(states) if setup.behaviour is not None else no_label
        carry_cup = None if setup.carry is None else setup.carry.cup
        result: dict[str, Any] = {"pour_error": pour_error(masses, BIN_TARGET_G)}
        result.update({f"bin_{i + 1}_g": float(m) for i, m in enumerate(masses)})
        result.update({
            "time_on_task": episode.steps * CONTROL_DT,
            "reached_goal": episode.success,
            "beads_lost": int(last["beads_lost"]),
            "beads_in_cup": int(last["beads_in_cup"]),
            "still_time": float(np.sum(speed < STILL_SPEED) * CONTROL_DT),
            "flowers_watered": measures.flowers_watered(masses),
            "top_two_share": measures.top_two_share(masses),
            "away_m": measures.away_from_user(cups),
            "phase_deviation_m": (measures.phase_deviation(cups, carry_cup)
                                  if carry_cup is not None else float("nan")),
            "path_deviation_m": (measures.path_deviation(cups, carry_cup)
                                 if carry_cup is not None else float("nan")),
            "tilted_fraction": float(tilted.mean()) if len(tilted) else float("nan"),
            "behaviour_fraction": (float(changed.mean()) if len(changed) and setup.behaviour
                                   is not None else float("nan")),
            "policy_seed": setup.policy_seed,
            "trial_cpu_s": cpu_s,
            "trial_wall_s": wall_s,
            "max_roll_deg": float(np.abs(roll).max()),
            "error": episode.error,
            "tip": trial.user.tip,
            "failure_step": _spill_step(episode),
        })
        if setup.history is not None:
            result.update(_imagined(setup.history, episode.index))
        for name, label in (("tilted", tilted), ("behaviour", changed)):
            tpr, fpr = oracle.flag_rates(episode.ood, label)
            result.update({f"tpr_{name}": tpr, f"fpr_{name}": fpr})
        result["intervention_cost"] = (oracle.intervention_cost(episode.ood, ~changed)
                                       if setup.behaviour is not None else float("nan"))
        result.update({
            "trajectory": cups.astype(np.float32),
            "speed": speed.astype(np.float32),
            "roll_deg": roll.astype(np.float32),
            "stopped": episode.stopped.copy(),
            "oracle_tilted": tilted,
            "oracle_behaviour": changed,
        })
        return result

    def replay_options(self, cfg, history, episode: int) -> dict[str, Any]:
        """Start the carry at episode ``episode``'s first cup pose, toward its recorded goal."""
        from ioda.tasks.pour import history_path
        from ioda.tasks.pour.history import episode_goals

        path = cfg.history or history_path(cfg.get("policy_seed", 0))
        goal = np.asarray(episode_goals(path)[episode], dtype=np.float64)
        first = history.states[history.episode_rows(episode)[0]].astype(np.float64)
        cup = goal - first[:3]  # observations hold goal - cup position
        return {"start": np.append(cup, first[3]), "goal": goal}

    def report_figures(self, frame, root: Path, out_dir: Path) -> list[Path]:
        from ioda.tasks.pour.figures import report_figures

        return list(report_figures(frame, root, out_dir) or [])


def _spill_step(episode: Episode) -> int:
    """The first step after which more beads were lost than at the reset, -1 if none."""
    from ioda.core.lead_time import first_true

    lost = np.array([info["beads_lost"] for info in episode.infos], dtype=np.int64)
    return first_true(lost[1:] > lost[0]) if len(lost) > 1 else -1


def _imagined(history, index: np.ndarray, start_steps: int = 20) -> dict[str, float]:
    """Where IODA's imagined states came from: the watched bed carry, or carries' first steps."""
    from ioda.tasks.pour.history import BED_EPISODE

    rows = np.asarray(index)[np.asarray(index) >= 0]
    if not len(rows):
        return {"imagined_bed_fraction": float("nan"), "imagined_start_fraction": float("nan")}
    ids = history.episode_ids
    first = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])  # each episode's first row
    step = np.arange(len(ids)) - first[np.searchsorted(first, np.arange(len(ids)), side="right") - 1]
    return {"imagined_bed_fraction": float(np.mean(ids[rows] == BED_EPISODE)),
            "imagined_start_fraction": float(np.mean(step[rows] < start_steps))}


def _watched(path: Path, history):
    """The carries of D the user watched, as a history (W is built from them)."""
    from ioda.core.files import read_npz
    from ioda.tasks.pour.history import WATCHED_EPISODES, watched_history

    data = read_npz(path, "history")
    if "watched_episodes" in data:
        episodes = tuple(int(e) for e in np.asarray(data["watched_episodes"]).ravel())
    else:
        episodes = WATCHED_EPISODES
        log.warning("%s does not say which carries the user watched; taking episodes %s",
                    path.name, list(episodes))
    return watched_history(history, episodes)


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
