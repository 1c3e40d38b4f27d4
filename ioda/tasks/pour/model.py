"""MJCF model of the flower-watering scene: a carried cup of beads above five bins on scales.

The paper's robot is a 7-dof Kinova Gen3 holding a cup. This model is a *stand-in*: the cup
hangs from a Cartesian gantry (slide joints x, y, z) plus a wrist-roll hinge whose axis is
the direction of travel (+x), so a positive roll tips the cup mouth toward -y and a negative
roll toward +y. Every joint is driven by a position servo and every moving body has
``gravcomp="1"``, so the arm holds itself up; only the beads load the servos.

Layout (metres, world frame, z up):

    cup carried from BED_START (-0.5, 0, 0.3) to BED_GOAL (+0.5, 0, 0.3)
    five bins ("flowers") centred at x = -0.4, -0.2, 0, 0.2, 0.4, y = 0, on the floor

Each bin is a static body whose weight (bin plus beads) is measured by a MuJoCo ``force``
sensor at its base: that sensor is the bin's scale. Bin floors reach below the ground so that
falling beads cannot tunnel through them.

Beads are free spheres (radius 5 mm, 2 g: the full 200 beads weigh 400 g, enough for five bins
of the paper's w = 68 g) in an open square cup (inner 8 x 8 x 7 cm, 12 mm walls). Rolling the
cup at 0.5 rad/s, the first bead leaves at about 80-85 deg and the cup is empty by about
115 deg. Physics options (CG solver, elliptic cones, 50 iterations, 2 ms step, bead
``margin=0``, ``solref="0.01 1"``), with the env freezing beads at rest, run a 200-bead trial
at 1.35x real time or faster on one core, 2.1x on average (README, "Speed").

`build_xml` turns a `PourLayout` into an XML string; `PourLayout.validate`
rejects layouts that cannot work (overlapping beads or bins, too many beads for the cup).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.validation import check_int

BIN_X: tuple[float, ...] = (-0.4, -0.2, 0.0, 0.2, 0.4)
"""Bin centres along x (m)."""
BED_START: tuple[float, float, float] = (-0.5, 0.0, 0.3)
"""Cup position at the start of the study's carry (m)."""
BED_GOAL: tuple[float, float, float] = (0.5, 0.0, 0.3)
"""Cup position at the end of the study's carry (m)."""
BIN_TARGET_G = 68.0
"""The paper's target mass per bin, w = 68 g."""

BEAD_RADIUS = 0.005
BEAD_MASS = 0.002  # kg; 200 beads = 400 g >= 5 x 68 g
FULL_BEADS = 200

# Joint ranges: x, y, z slides (m) and roll hinge (rad).
JOINT_RANGE = np.array([[-0.8, 0.8], [-0.4, 0.4], [0.15, 0.6], [-2.7, 2.7]])
# Arm inertia: light carriages and a cup with explicit inertia, plus motor armature, so that
# the inertia each servo drives is known and its damping can be set to critical.
CARRIAGE_MASS = 0.05  # kg, each of the x, y, z carriages
CUP_MASS = 0.25  # kg, the empty cup
CUP_INERTIA = (4e-4, 4e-4, 3e-4)  # kg m^2 about the cup frame's axes
SLIDE_ARMATURE = 0.5  # kg
ROLL_ARMATURE = 0.01  # kg m^2
SERVO_KP = (1500.0, 1500.0, 1500.0, 20.0)  # N/m for x, y, z; N m/rad for roll


def servo_kv() -> tuple[float, ...]:
    """Critical damping ``2 sqrt(kp * inertia)`` of each servo for the empty cup."""
    below = (3, 2, 1)  # carriages moved by the x, y, z slides
    inertia = [SLIDE_ARMATURE + n * CARRIAGE_MASS + CUP_MASS for n in below]
    inertia.append(ROLL_ARMATURE + CUP_INERTIA[0])
    return tuple(2 * math.sqrt(kp * m) for kp, m in zip(SERVO_KP, inertia, strict=True))


@dataclass(frozen=True)
class PourLayout:
    """Parameters of the scene.

    Attributes:
        n_beads: Number of beads in the cup at the start (0 for fast training).
        bead_radius: Bead radius (m).
        bead_mass: Mass of one bead (kg).
        bead_spacing: Centre distance of the initial bead grid (m); ``None`` means
            ``2.2 * bead_radius``. Must be at least ``2 * bead_radius``.
        cup_half_width: Inner half-width of the square cup (m).
        cup_height: Inner height of the cup (m); the cup frame is at its inner centre.
        cup_wall: Wall and floor thickness of the cup (m).
        bin_x: Bin centres along x (m).
        bin_y: Bin centre along y (m), shared by all bins.
        bin_half_size: Inner half-extent of a bin along x and y (m).
        bin_height: Height of the bin walls (m).
        bin_wall: Wall thickness of the bins (m).
    """

    n_beads: int = FULL_BEADS
    bead_radius: float = BEAD_RADIUS
    bead_mass: float = BEAD_MASS
    bead_spacing: float | None = None
    cup_half_width: float = 0.04
    cup_height: float = 0.07
    cup_wall: float = 0.012
    bin_x: tuple[float, ...] = BIN_X
    bin_y: float = 0.0
    bin_half_size: tuple[float, float] = (0.08, 0.13)
    bin_height: float = 0.08
    bin_wall: float = 0.012

    @property
    def spacing(self) -> float:
        """Centre distance of the initial bead grid (m)."""
        return 2.2 * self.bead_radius if self.bead_spacing is None else self.bead_spacing

    def grid_shape(self) -> tuple[int, int]:
        """Beads per row (and per column) and layers that fit in the cup."""
        r, s = self.bead_radius, self.spacing
        per_row = int(math.floor((2 * self.cup_half_width - 2 * r) / s)) + 1
        layers = int(math.floor((self.cup_height - 2 * r) / s)) + 1
        return max(per_row, 0), max(layers, 0)

    @property
    def capacity(self) -> int:
        """Largest ``n_beads`` whose initial grid fits inside the cup."""
        per_row, layers = self.grid_shape()
        return per_row * per_row * layers

    def validate(self) -> PourLayout:
        """Check the layout and return it.

        Raises:
            IODAError: If a size is not positive, beads overlap at the start, the cup
                cannot hold ``n_beads``, or two bins overlap.
        """
        _check_positive("bead_radius", self.bead_radius)
        _check_positive("bead_mass", self.bead_mass)
        for name in ("cup_half_width", "cup_height", "cup_wall", "bin_height", "bin_wall"):
            _check_positive(name, getattr(self, name))
        check_int("n_beads", self.n_beads, low=0)
        if self.spacing < 2 * self.bead_radius:
            raise IODAError(
                f"bead_spacing={self.spacing:g} m makes the beads overlap at the start: it must "
                f"be at least 2 * bead_radius = {2 * self.bead_radius:g} m"
            )
        if self.n_beads > self.capacity:
            raise IODAError(
                f"n_beads={self.n_beads} does not fit in the cup: at most {self.capacity} beads "
                f"of radius {self.bead_radius:g} m (spacing {self.spacing:g} m) are accepted"
            )
        self._check_bins()
        return self

    def _check_bins(self) -> None:
        if len(self.bin_x) == 0:
            raise IODAError("bin_x=() must name at least one bin centre")
        hx, hy = self.bin_half_size
        _check_positive("bin_half_size[0]", hx)
        _check_positive("bin_half_size[1]", hy)
        xs = sorted(self.bin_x)
        min_gap = 2 * (hx + self.bin_wall)
        for a, b in zip(xs, xs[1:], strict=False):
            if b - a < min_gap:
                raise IODAError(
                    f"bins at x={a:g} and x={b:g} overlap: bin centres must be at least "
                    f"{min_gap:g} m apart (2 * (bin_half_size[0] + bin_wall))"
                )

    def bead_grid(self) -> np.ndarray:
        """Initial bead centres in the cup frame, ``(n_beads, 3)``, bottom layer first."""
        per_row, _ = self.grid_shape()
        s, r = self.spacing, self.bead_radius
        offsets = (np.arange(per_row) - (per_row - 1) / 2) * s
        idx = np.arange(self.n_beads)
        layer, rest = np.divmod(idx, per_row * per_row)
        row, col = np.divmod(rest, per_row)
        z = -self.cup_height / 2 + r + 0.5 * (s - 2 * r) + layer * s
        return np.stack([offsets[col], offsets[row], z], axis=1)


def _check_positive(name: str, value: float) -> None:
    if not value > 0:
        raise IODAError(f"{name}={value!r} must be > 0")


def _box(name: str, size, pos, rgba: str, extra: str = "") -> str:
    s = " ".join(f"{v:.5g}" for v in size)
    p = " ".join(f"{v:.5g}" for v in pos)
    return f'<geom name="{name}" type="box" size="{s}" pos="{p}" rgba="{rgba}" {extra}/>'


def _cup_geoms(lay: PourLayout) -> list[str]:
    a, h, w = lay.cup_half_width, lay.cup_height / 2, lay.cup_wall
    rgba, cls = "0.85 0.85 0.95 0.45", 'class="solid"'
    return [
        _box("cup_floor", (a + w, a + w, w / 2), (0, 0, -h - w / 2), rgba, cls),
        _box("cup_wall_px", (w / 2, a + w, h), (a + w / 2, 0, 0), rgba, cls),
        _box("cup_wall_nx", (w / 2, a + w, h), (-a - w / 2, 0, 0), rgba, cls),
        _box("cup_wall_py", (a, w / 2, h), (0, a + w / 2, 0), rgba, cls),
        _box("cup_wall_ny", (a, w / 2, h), (0, -a - w / 2, 0), rgba, cls),
    ]


def _bin_body(i: int, x: float, lay: PourLayout) -> str:
    hx, hy = lay.bin_half_size
    w, hh = lay.bin_wall, lay.bin_height / 2
    rgba, cls = "0.45 0.3 0.2 1", 'class="solid"'
    geoms = [
        # The floor reaches below the ground (static geoms do not collide) so that fast
        # beads cannot tunnel through it.
        _box(f"bin{i}_floor", (hx + w, hy + w, 0.025), (0, 0, w - 0.025), "0.2 0.5 0.2 1", cls),
        _box(f"bin{i}_px", (w / 2, hy + w, hh), (hx + w / 2, 0, hh), rgba, cls),
        _box(f"bin{i}_nx", (w / 2, hy + w, hh), (-hx - w / 2, 0, hh), rgba, cls),
        _box(f"bin{i}_py", (hx, w / 2, hh), (0, hy + w / 2, hh), rgba, cls),
        _box(f"bin{i}_ny", (hx, w / 2, hh), (0, -hy - w / 2, hh), rgba, cls),
    ]
    return (
        f'<body name="bin{i}" pos="{x:.5g} {lay.bin_y:.5g} 0">'
        f'<site name="scale{i}" size="0.01"/>{"".join(geoms)}</body>'
    )


def _bead_bodies(lay: PourLayout) -> list[str]:
    # Placed in the cup at BED_START; the environment moves them on reset.
    pos = lay.bead_grid() + np.asarray(BED_START)
    return [
        f'<body name="bead{i}" pos="{x:.5g} {y:.5g} {z:.5g}"><freejoint name="bead{i}"/>'
        f'<geom name="bead{i}" class="bead"/></body>'
        for i, (x, y, z) in enumerate(pos)
    ]


def _gantry(lay: PourLayout) -> str:
    """The x, y and z slide carriages, each carrying the next, the last the cup on its roll hinge."""
    inertia = " ".join(f"{v:g}" for v in CUP_INERTIA)
    lo, hi = JOINT_RANGE[3]
    xml = (f'          <body name="cup" gravcomp="1">\n'
           f'            <joint name="roll" type="hinge" axis="1 0 0" range="{lo:g} {hi:g}"\n'
           f'                   armature="{ROLL_ARMATURE:g}"/>\n'
           f'            <inertial pos="0 0 0" mass="{CUP_MASS:g}" diaginertia="{inertia}"/>\n'
           f'            <site name="cup" size="0.01" rgba="1 0 0 1"/>\n'
           f'            {"".join(_cup_geoms(lay))}\n'
           f'          </body>')
    for depth in (2, 1, 0):  # innermost first: z carries the cup, y carries z, x carries y
        axis, pad = "xyz"[depth], " " * (4 + 2 * depth)
        direction = " ".join("1" if i == depth else "0" for i in range(3))
        lo, hi = JOINT_RANGE[depth]
        xml = (f'{pad}<body name="carriage_{axis}" gravcomp="1">\n'
               f'{pad}  <joint name="{axis}" type="slide" axis="{direction}" range="{lo:g} {hi:g}"\n'
               f'{pad}         armature="{SLIDE_ARMATURE:g}"/>\n'
               f'{pad}  <inertial pos="0 0 0" mass="{CARRIAGE_MASS:g}" diaginertia="1e-4 1e-4 1e-4"/>\n'
               f'{xml}\n'
               f'{pad}</body>')
    return xml.lstrip()


def build_xml(layout: PourLayout | None = None) -> str:
    """Build the MJCF XML string for ``layout`` (validated first).

    Args:
        layout: Scene parameters; the default is the full study scene (200 beads).

    Returns:
        The MJCF document as a string.

    Raises:
        IODAError: If the layout is invalid (see `PourLayout.validate`).
    """
    lay = (layout or PourLayout()).validate()
    rng = JOINT_RANGE
    servos = "".join(
        f'<position name="{j}" joint="{j}" kp="{kp:g}" kv="{kv:g}" ctrlrange="{lo:g} {hi:g}"/>'
        for j, kp, kv, (lo, hi) in zip(("x", "y", "z", "roll"), SERVO_KP, servo_kv(), rng, strict=True)
    )
    sensors = "".join(f'<force name="scale{i}" site="scale{i}"/>' for i in range(len(lay.bin_x)))
    bins = "".join(_bin_body(i, x, lay) for i, x in enumerate(lay.bin_x))
    return f"""<mujoco model="ioda_pour">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" solver="CG" cone="elliptic" tolerance="1e-6" iterations="50"
          integrator="implicitfast"/>
  <size memory="64M"/>
  <visual><global offwidth="640" offheight="480"/><quality shadowsize="1024"/></visual>
  <default>
    <default class="solid"><geom contype="0" conaffinity="1" friction="0.6"/></default>
    <default class="bead">
      <geom type="sphere" size="{lay.bead_radius:g}" mass="{lay.bead_mass:g}" contype="1"
            conaffinity="1" margin="0" solref="0.01 1" friction="0.6" rgba="0.2 0.45 0.95 1"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 -0.5 1.5" dir="0 0.3 -1" diffuse="0.8 0.8 0.8"/>
    <camera name="side" pos="1.0 -1.2 0.75" xyaxes="0.768 0.640 0 -0.239 0.287 0.927"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.75 0.7 0.6 1" class="solid"/>
    {bins}
    {_gantry(lay)}
    {"".join(_bead_bodies(lay))}
  </worldbody>
  <actuator>{servos}</actuator>
  <sensor>{sensors}</sensor>
</mujoco>
"""
