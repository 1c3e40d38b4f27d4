"""``PourEnv``: carry a cup of beads along a flower bed (the paper's flower-watering study).

The robot (a Cartesian stand-in for the paper's Kinova Gen3, see
[`ioda.tasks.pour.model`][ioda.tasks.pour.model]) carries a cup from a start to a goal
position. In the study, the RL policy drives the cup's x, y, z while a user drives the
wrist roll to pour beads into five bins on scales.

Control: one step lasts 0.05 s (25 physics substeps of 2 ms). The action in ``[-1, 1]^4`` is
``(vx, vy, vz, roll rate)``, scaled to 0.1 m/s per axis and 1.5 rad/s. It is integrated into
the position-servo targets at every substep, so the targets ramp smoothly.

Pace: the study's arm carried the cup slowly enough for novices to water five flowers in
one pass, within a 60 s trial. The speed limits here (0.1 m/s per axis, and the spill
rule's 0.075 m/s) make the trained policies carry the 1 m bed in about 15 s, in the middle
of 10-20 s: the cup is then over each 16 cm bin for about 2 s, time for a person to roll
to the pour angle (about 1 s at the wrist's 1.5 rad/s), pour, and roll back.

Observation (float32, 8 values, no bead state): ``goal - cup position`` (3, m), roll (1, rad),
cup velocity / 0.1 (3), roll rate / 1.5 (1).

Reward (the paper's: a cost per step, a spill penalty, a bonus at the goal, plus
potential-based progress shaping and a graded tilt cost): every step ``(d_prev - d) / (0.1
m/s * 0.05 s) - 0.1 - 2 (roll / 30 deg)^2 - 1.0 * spill``, where ``d`` is the cup-goal
distance (m) after the step and ``d_prev`` before it (+1 for a step at full speed toward
the goal). The tilt cost makes the policy carry the cup level, as a cup of liquid is
carried (without it SAC leaves the roll anywhere inside the spill rule, up to 20 deg).
``spill`` is 1 when the spill rule fires: ``|roll| > 30 deg`` or the peak cup
speed over the step's substeps exceeds 0.075 m/s (physics alone spills almost nothing from a
level cup, so "moving too fast" is a rule on speed). Reaching ``d < 5 cm`` adds +10 and ends
the episode. Episodes are truncated after ``max_steps`` steps (500 by default, 25 s; the
study's 60 s are 1200 steps).

Speed: a bead that has come to rest on a bin's floor or on the ground is frozen where it
lies, so it costs almost nothing, and its weight still counts on its bin's scale
([`ioda.tasks.pour.beads`][ioda.tasks.pour.beads]); beads in the cup or in flight are never
frozen (``freeze_settled=False`` keeps every bead live).

Bead bookkeeping (``n_beads > 0``, kept by [`Beads`][ioda.tasks.pour.beads.Beads]) is
reported in ``info``: beads in the cup, counted bead mass per bin, scale readings per bin
(MuJoCo force sensors, tared), beads lost on the floor, and ``spilling`` (beads left the cup
during the step). A diverging simulation ends the episode
with ``info["error"]`` instead of raising.
"""

from __future__ import annotations

import os
from typing import Any

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # headless offscreen rendering; set before importing mujoco

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from ioda.core.errors import IODAError
from ioda.core.validation import check_int
from ioda.tasks.pour.beads import Beads, pour_error
from ioda.tasks.pour.model import (
    BEAD_MASS,
    BEAD_RADIUS,
    BED_GOAL,
    BED_START,
    BIN_X,
    JOINT_RANGE,
    PourLayout,
    build_xml,
)

CONTROL_DT = 0.05
N_SUBSTEPS = 25
MAX_SPEED = 0.1  # m/s per axis at |action| = 1
MAX_ROLL_RATE = 1.5  # rad/s at |action| = 1
SPILL_ROLL_DEG = 30.0
SPILL_SPEED = 0.075  # m/s
GOAL_TOLERANCE = 0.05  # m
GOAL_BONUS = 10.0
STEP_COST = 0.1
TILT_COST = 2.0  # reward lost per step at the spill roll, quadratic in the roll
SETTLE_TIME = 0.4  # s of physics before an episode with beads, to let them come to rest

# Region where the carry task samples starts and goals (x, y, z; m).
WORKSPACE = np.array([[-0.6, 0.6], [-0.15, 0.15], [0.22, 0.42]])
START_ROLL_DEG = 10.0  # carry task: initial roll uniform in +-10 deg
BED_NOISE = 0.05  # carry task: noise (m) around the bed ends for bed-like episodes

# Observations are clipped to these bounds (they are only reached by a diverging simulation).
OBS_BOUND = np.array([2.0, 2.0, 2.0, np.pi, 10.0, 10.0, 10.0, 10.0], dtype=np.float32)

_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


class PourEnv(gym.Env):
    """Carry a cup of beads from a start to a goal over a bed of five bins on scales.

    Args:
        n_beads: Beads in the cup (0 for fast training; 200 is the full study count).
        task: ``"carry"`` samples starts and goals (training); ``"bed"`` always carries from
            `BED_START` to `BED_GOAL` (the study).
        max_steps: Steps before truncation.
        curriculum: Goal-distance scale in ``[0, 1]`` for the carry task (see
            `set_curriculum`).
        render_mode: ``None`` or ``"rgb_array"`` (offscreen).
        bead_radius: Bead radius (m).
        bead_mass: Bead mass (kg).
        bin_x: Bin centres along x (m).
        width: Width of rendered frames (pixels, at most 640).
        height: Height of rendered frames (pixels, at most 480).
        start_roll_deg: The carry task's initial roll is uniform in ``+-start_roll_deg``
            (training varies it; the history's carries start level, as a cup of beads does).
        freeze_settled: Freeze beads at rest in a bin or on the floor (see above).

    Raises:
        IODAError: For an unknown ``task`` or ``render_mode``, or an invalid layout.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1 / CONTROL_DT)}

    def __init__(
        self,
        n_beads: int = 0,
        task: str = "carry",
        max_steps: int = 500,
        curriculum: float = 1.0,
        render_mode: str | None = None,
        bead_radius: float = BEAD_RADIUS,
        bead_mass: float = BEAD_MASS,
        bin_x: tuple[float, ...] = BIN_X,
        width: int = 480,
        height: int = 360,
        start_roll_deg: float = START_ROLL_DEG,
        freeze_settled: bool = True,
    ):
        if task not in ("carry", "bed"):
            raise IODAError(f"task={task!r} is unknown: use 'carry' or 'bed'")
        if render_mode not in (None, "rgb_array"):
            raise IODAError(f"render_mode={render_mode!r} is unsupported: use None or 'rgb_array'")
        check_int("max_steps", max_steps, low=1)
        self.layout = PourLayout(
            n_beads=n_beads, bead_radius=bead_radius, bead_mass=bead_mass, bin_x=tuple(bin_x)
        ).validate()
        self.task, self.max_steps, self.render_mode = task, max_steps, render_mode
        self.width, self.height = width, height
        if not 0 <= start_roll_deg <= SPILL_ROLL_DEG:
            raise IODAError(f"start_roll_deg={start_roll_deg!r} must be in [0, {SPILL_ROLL_DEG:g}]")
        self.start_roll_deg = float(start_roll_deg)
        self.set_curriculum(curriculum)
        self.model = mujoco.MjModel.from_xml_string(build_xml(self.layout))
        self.data = mujoco.MjData(self.model)
        self.beads = Beads(self.model, self.data, self.layout)
        """The bead bookkeeping of the scene."""
        self.freeze_settled = bool(freeze_settled)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, dtype=np.float32)
        self._renderer: mujoco.Renderer | None = None
        self._target = np.zeros(4)
        self.goal = np.asarray(BED_GOAL, dtype=float)
        self._steps = 0
        self._beads_in_cup = 0
        self._diverged = False

    # ----------------------------------------------------------------- public helpers
    @property
    def n_bins(self) -> int:
        """Number of bins (flowers)."""
        return len(self.layout.bin_x)

    @property
    def n_beads(self) -> int:
        """Number of beads in the scene."""
        return self.layout.n_beads

    def set_curriculum(self, frac: float) -> None:
        """Scale the carry task's start-goal distance by ``frac`` in ``[0, 1]``."""
        if not 0.0 <= frac <= 1.0:
            raise IODAError(f"curriculum={frac!r} must be in [0, 1]")
        self.curriculum = float(frac)

    @property
    def cup_pos(self) -> np.ndarray:
        """Cup position (m), a copy."""
        return self.data.qpos[:3].copy()

    @property
    def roll(self) -> float:
        """Wrist roll (rad); positive tips the cup mouth toward -y."""
        return float(self.data.qpos[3])

    def bead_positions(self) -> np.ndarray:
        """Bead centres in the world frame, ``(n_beads, 3)``."""
        return self.beads.positions()

    def beads_in_cup_mask(self) -> np.ndarray:
        """Which beads are inside the cup's inner volume (up to one radius above the rim)."""
        return self.beads.in_cup_mask()

    def beads_in_bins(self) -> np.ndarray:
        """Bin index of each bead, or -1 for beads in no bin, ``(n_beads,)``."""
        return self.beads.in_bins()

    def bin_masses_g(self) -> np.ndarray:
        """Counted bead mass in each bin (g)."""
        return self.beads.bin_masses_g()

    def scale_readings_g(self) -> np.ndarray:
        """Each bin's scale reading (g), frozen beads included ([Beads][ioda.tasks.pour.beads.Beads])."""
        return self.beads.scale_readings_g()

    @property
    def n_frozen(self) -> int:
        """How many beads are frozen where they came to rest."""
        return int(self.beads.frozen.sum())

    def beads_lost(self) -> int:
        """Beads resting on the floor: not in the cup, not in a bin."""
        return self.beads.lost()

    # ------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the scene; ``options`` may set ``"start"`` (xyz or xyz+roll) and ``"goal"``."""
        super().reset(seed=seed)
        options = options or {}
        start, goal = self._sample_start_goal()
        if options.get("start") is not None:
            start = self._parse_start(options["start"])
        if options.get("goal") is not None:
            goal = np.asarray(options["goal"], dtype=float).reshape(3)
        self.goal = np.clip(goal, JOINT_RANGE[:3, 0], JOINT_RANGE[:3, 1])
        self._place(start)
        self._steps, self._diverged = 0, False
        self._beads_in_cup = int(self.beads_in_cup_mask().sum())
        info = self._info(peak_speed=0.0, spill_rule=False, spilling=False)
        return self._obs(), info

    def step(self, action):
        """Advance one control period (25 substeps) with ``action = (vx, vy, vz, roll rate)``."""
        if self._diverged:
            info = self._info(0.0, False, False)
            info["error"] = "simulation diverged; call reset()"
            return self._obs(), 0.0, True, False, info
        action = np.clip(np.asarray(action, dtype=float).reshape(4), -1.0, 1.0)
        rate = action * np.array([MAX_SPEED] * 3 + [MAX_ROLL_RATE])
        d_prev = float(np.linalg.norm(self.goal - self.cup_pos))
        peak_speed, error = self._simulate(rate)
        if error is None and self.freeze_settled and self.n_beads:
            self.beads.freeze_resting()
        self._steps += 1
        in_cup = int(self.beads_in_cup_mask().sum())
        spilling = in_cup < self._beads_in_cup
        self._beads_in_cup = in_cup
        spill_rule = abs(np.degrees(self.roll)) > SPILL_ROLL_DEG or peak_speed > SPILL_SPEED
        d = float(np.linalg.norm(self.goal - self.cup_pos))
        tilt = TILT_COST * (np.degrees(self.roll) / SPILL_ROLL_DEG) ** 2
        reward = (d_prev - d) / (MAX_SPEED * CONTROL_DT) - STEP_COST - tilt - float(spill_rule)
        success = d < GOAL_TOLERANCE and error is None
        if success:
            reward += GOAL_BONUS
        info = self._info(peak_speed, spill_rule, spilling)
        info["is_success"] = success
        if error is not None:
            info["error"] = error
            reward = 0.0
        terminated = success or error is not None
        truncated = not terminated and self._steps >= self.max_steps
        return self._obs(), float(reward), terminated, truncated, info

    def render(self):
        """Return an RGB frame ``(height, width, 3)`` from the side camera, or ``None``."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera="side")
        return self._renderer.render()

    def close(self):
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ internals
    def _sample_start_goal(self) -> tuple[np.ndarray, np.ndarray]:
        if self.task == "bed":
            return np.array([*BED_START, 0.0]), np.asarray(BED_GOAL, dtype=float)
        rng = self.np_random
        lo, hi = WORKSPACE[:, 0], WORKSPACE[:, 1]
        if rng.random() < 0.5:  # along the bed, in either direction
            ends = np.array([BED_START, BED_GOAL])
            if rng.random() < 0.5:
                ends = ends[::-1]
            start, goal = ends + rng.uniform(-BED_NOISE, BED_NOISE, size=(2, 3))
        else:
            start, goal = rng.uniform(lo, hi), rng.uniform(lo, hi)
        goal = start + self.curriculum * (goal - start)
        roll = np.radians(rng.uniform(-self.start_roll_deg, self.start_roll_deg))
        return np.append(np.clip(start, lo, hi), roll), np.clip(goal, lo, hi)

    @staticmethod
    def _parse_start(start) -> np.ndarray:
        start = np.asarray(start, dtype=float).ravel()
        if start.size not in (3, 4):
            raise IODAError(f"options['start'] has {start.size} values: give xyz or xyz+roll")
        return np.append(start, 0.0) if start.size == 3 else start

    def _place(self, start: np.ndarray) -> None:
        """Put the cup at ``start`` (xyz + roll), at rest, with the beads settled inside."""
        mujoco.mj_resetData(self.model, self.data)
        self.beads.thaw()
        self._target = np.clip(start, JOINT_RANGE[:, 0], JOINT_RANGE[:, 1])
        self.data.qpos[:4] = self._target
        self.data.ctrl[:] = self._target
        if self.n_beads:
            self.beads.place(self.np_random)
            n_settle = round(SETTLE_TIME / self.model.opt.timestep)
            mujoco.mj_step(self.model, self.data, nstep=n_settle)
        mujoco.mj_forward(self.model, self.data)

    def _simulate(self, rate: np.ndarray) -> tuple[float, str | None]:
        """Run the substeps with ramping servo targets; return peak speed and any error."""
        dt = self.model.opt.timestep
        lo, hi = JOINT_RANGE[:, 0], JOINT_RANGE[:, 1]
        warnings_before = self._warning_count()
        peak = 0.0
        for _ in range(N_SUBSTEPS):
            self._target = np.clip(self._target + rate * dt, lo, hi)
            self.data.ctrl[:] = self._target
            mujoco.mj_step(self.model, self.data)
            if self._warning_count() > warnings_before or not self._finite():
                self._diverged = True
                mujoco.mj_resetData(self.model, self.data)
                mujoco.mj_forward(self.model, self.data)
                return peak, "simulation diverged (non-finite or unstable qpos/qvel/qacc)"
            peak = max(peak, float(np.linalg.norm(self.data.qvel[:3])))
        return peak, None

    def _warning_count(self) -> int:
        return int(sum(self.data.warning[w].number for w in _DIVERGENCE_WARNINGS))

    def _finite(self) -> bool:
        return bool(np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all())

    def _obs(self) -> np.ndarray:
        q, v = self.data.qpos, self.data.qvel
        obs = np.concatenate([self.goal - q[:3], q[3:4], v[:3] / MAX_SPEED, v[3:4] / MAX_ROLL_RATE])
        obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        return np.clip(obs, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def _info(self, peak_speed: float, spill_rule: bool, spilling: bool) -> dict[str, Any]:
        return {
            "cup_pos": self.cup_pos,
            "goal": self.goal.copy(),
            "distance": float(np.linalg.norm(self.goal - self.cup_pos)),
            "roll_deg": float(np.degrees(self.roll)),
            "peak_speed": float(peak_speed),
            "spill_rule": bool(spill_rule),
            "spilling": bool(spilling),
            "beads_in_cup": self._beads_in_cup,
            "bin_mass_g": self.bin_masses_g(),
            "scale_g": self.scale_readings_g(),
            "beads_lost": self.beads_lost(),
            "pour_error_g": pour_error(self.bin_masses_g()),
            "is_success": False,
        }
