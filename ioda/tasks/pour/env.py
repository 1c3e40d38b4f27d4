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

Speed: a bead that has come down on a bin's floor or on the ground (``REST_STEPS`` control
steps with a vertical speed below ``REST_SPEED``) is frozen where it lies: its contacts are
switched off and its dofs heavily damped, so it costs almost nothing; its weight still
counts on its bin's scale. Beads in the cup or in flight are never frozen
(``freeze_settled=False`` keeps every bead live).

Bead bookkeeping (``n_beads > 0``) is reported in ``info``: beads in the cup, counted bead
mass per bin, scale readings per bin (MuJoCo force sensors, tared), beads lost on the floor,
and ``spilling`` (beads left the cup during the step). A diverging simulation ends the episode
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

from ioda.core.validation import IODAError
from ioda.tasks.pour.model import (
    BEAD_MASS,
    BEAD_RADIUS,
    BED_GOAL,
    BED_START,
    BIN_TARGET_G,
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
REST_SPEED = 0.01  # m/s: a bead on a bin's floor or the ground, vertically this slow ...
REST_STEPS = 4  # ... for this many control steps, is frozen
FROZEN_DAMPING = 1e4  # N s/m on a frozen bead's dofs: it sinks under gravity at 2e-6 m/s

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


def pour_error(bin_masses_g, target_g: float = BIN_TARGET_G) -> float:
    """The paper's pour error: total deficit of the bins below ``target_g`` (g)."""
    return float(np.sum(np.maximum(target_g - np.asarray(bin_masses_g, dtype=float), 0.0)))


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
        if max_steps < 1:
            raise IODAError(f"max_steps={max_steps} must be >= 1")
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
        bins = [self.model.body(f"bin{i}").id for i in range(self.n_bins)]
        self._scale_tare = self.model.body_subtreemass[bins] * -self.model.opt.gravity[2]
        self.freeze_settled = bool(freeze_settled)
        self._bead_geoms = np.array([self.model.geom(f"bead{i}").id for i in range(self.n_beads)],
                                    dtype=int)
        self._bead_bodies = np.array([self.model.body(f"bead{i}").id for i in range(self.n_beads)],
                                     dtype=int)
        self._frozen = np.zeros(self.n_beads, dtype=bool)
        self._rest = np.zeros(self.n_beads, dtype=int)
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
        return self.data.qpos[4:].reshape(-1, 7)[:, :3].copy()

    def beads_in_cup_mask(self) -> np.ndarray:
        """Which beads are inside the cup's inner volume (up to one radius above the rim)."""
        lay = self.layout
        rel = self.bead_positions() - self.data.qpos[:3]
        c, s = np.cos(self.roll), np.sin(self.roll)
        y_cup = c * rel[:, 1] + s * rel[:, 2]
        z_cup = -s * rel[:, 1] + c * rel[:, 2]
        a, h = lay.cup_half_width, lay.cup_height / 2
        return (
            (np.abs(rel[:, 0]) < a)
            & (np.abs(y_cup) < a)
            & (z_cup > -h - lay.bead_radius)
            & (z_cup < h + lay.bead_radius)
        )

    def beads_in_bins(self) -> np.ndarray:
        """Bin index of each bead, or -1 for beads in no bin, ``(n_beads,)``."""
        lay = self.layout
        pos = self.bead_positions()
        hx, hy = lay.bin_half_size
        idx = np.full(len(pos), -1)
        inside_y = np.abs(pos[:, 1] - lay.bin_y) < hy
        low = pos[:, 2] < lay.bin_height + lay.bead_radius
        for i, x in enumerate(lay.bin_x):
            idx[(np.abs(pos[:, 0] - x) < hx) & inside_y & low] = i
        return idx

    def bin_masses_g(self) -> np.ndarray:
        """Counted bead mass in each bin (g)."""
        counts = np.bincount(self.beads_in_bins() + 1, minlength=self.n_bins + 1)[1:]
        return counts * self.layout.bead_mass * 1000.0

    def scale_readings_g(self) -> np.ndarray:
        """Each bin's scale: vertical force-sensor reading minus the empty bin, in grams.

        Frozen beads (see the module's Speed note) no longer press on the bin; their mass
        is added to the reading of the bin they lie in.
        """
        fz = self.data.sensordata.reshape(-1, 3)[:, 2]
        reading = (fz - self._scale_tare) / -self.model.opt.gravity[2] * 1000.0
        if self._frozen.any():
            where = self.beads_in_bins()[self._frozen]
            counts = np.bincount(where[where >= 0], minlength=self.n_bins)
            reading = reading + counts * self.layout.bead_mass * 1000.0
        return reading

    @property
    def n_frozen(self) -> int:
        """How many beads are frozen where they came to rest."""
        return int(self._frozen.sum())

    def beads_lost(self) -> int:
        """Beads resting on the floor: not in the cup, not in a bin."""
        on_floor = self.bead_positions()[:, 2] < 2 * self.layout.bead_radius
        return int(np.sum(on_floor & ~self.beads_in_cup_mask() & (self.beads_in_bins() < 0)))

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
            self._freeze_resting()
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
        self._thaw()
        self._target = np.clip(start, JOINT_RANGE[:, 0], JOINT_RANGE[:, 1])
        self.data.qpos[:4] = self._target
        self.data.ctrl[:] = self._target
        if self.n_beads:
            self._place_beads()
            n_settle = round(SETTLE_TIME / self.model.opt.timestep)
            mujoco.mj_step(self.model, self.data, nstep=n_settle)
        mujoco.mj_forward(self.model, self.data)

    def _place_beads(self) -> None:
        lay = self.layout
        jitter = 0.45 * (lay.spacing - 2 * lay.bead_radius)
        local = lay.bead_grid() + self.np_random.uniform(-jitter, jitter, size=(lay.n_beads, 3))
        c, s = np.cos(self.roll), np.sin(self.roll)
        rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        beads = self.data.qpos[4:].reshape(-1, 7)
        beads[:, :3] = local @ rot.T + self.data.qpos[:3]
        beads[:, 3:] = [1.0, 0.0, 0.0, 0.0]

    def _freeze_resting(self) -> None:
        """Freeze the beads that have lain on a bin's floor or the ground for REST_STEPS steps.

        Spheres roll on without rolling friction; a bead rolling on a bin's floor or on the
        ground cannot leave it (the walls are 8 cm high), so it is frozen too.
        """
        lay = self.layout
        vel = self.data.qvel[4:].reshape(-1, 6)[:, :3]
        low = self.bead_positions()[:, 2] < lay.bin_wall + 2.5 * lay.bead_radius  # not stacked
        resting = low & (np.abs(vel[:, 2]) < REST_SPEED) & ~self._frozen
        self._rest = np.where(resting, self._rest + 1, 0)
        new = self._rest >= REST_STEPS
        if not new.any():
            return
        for field in ("geom_contype", "geom_conaffinity"):
            getattr(self.model, field)[self._bead_geoms[new]] = 0
        for field in ("body_contype", "body_conaffinity"):  # the broadphase's filter
            getattr(self.model, field)[self._bead_bodies[new]] = 0
        self.model.dof_damping[4:].reshape(-1, 6)[new] = FROZEN_DAMPING
        self.data.qvel[4:].reshape(-1, 6)[new] = 0.0
        self._frozen |= new

    def _thaw(self) -> None:
        """Make every bead live again (on reset)."""
        if self._frozen.any():
            for field in ("geom_contype", "geom_conaffinity"):
                getattr(self.model, field)[self._bead_geoms] = 1
            for field in ("body_contype", "body_conaffinity"):
                getattr(self.model, field)[self._bead_bodies] = 1
            self.model.dof_damping[4:] = 0.0
        self._frozen[:] = False
        self._rest[:] = 0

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


def save_video(frames, path, fps: float = PourEnv.metadata["render_fps"]) -> None:
    """Write RGB ``frames`` (a sequence of ``(h, w, 3)`` uint8 arrays) to a looping GIF."""
    from PIL import Image

    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    if not images:
        raise IODAError("save_video needs at least one frame")
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
