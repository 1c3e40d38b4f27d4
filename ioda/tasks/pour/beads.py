"""The beads of [`PourEnv`][ioda.tasks.pour.env.PourEnv]: where they are, what the scales read.

[`Beads`][ioda.tasks.pour.beads.Beads] keeps the bead bookkeeping of one MuJoCo scene: which
beads are in the cup, in each bin, or lost on the floor; each bin's counted mass and its
scale reading (a MuJoCo force sensor, tared); placing the beads in the cup at a reset; and
freezing beads at rest.

Freezing: a bead that has come down on a bin's floor or on the ground (`REST_STEPS` control
steps with a vertical speed below `REST_SPEED`) is frozen where it lies: its contacts are
switched off and its dofs heavily damped, so it costs almost nothing; its weight still
counts on its bin's scale. Beads in the cup or in flight are never frozen.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ioda.tasks.pour.model import BIN_TARGET_G, PourLayout

if TYPE_CHECKING:  # the env imports mujoco, after choosing its GL backend
    import mujoco

REST_SPEED = 0.01  # m/s: a bead on a bin's floor or the ground, vertically this slow ...
REST_STEPS = 4  # ... for this many control steps, is frozen
FROZEN_DAMPING = 1e4  # N s/m on a frozen bead's dofs: it sinks under gravity at 2e-6 m/s


def pour_error(bin_masses_g, target_g: float = BIN_TARGET_G) -> float:
    """The paper's pour error: total deficit of the bins below ``target_g`` (g)."""
    return float(np.sum(np.maximum(target_g - np.asarray(bin_masses_g, dtype=float), 0.0)))


class Beads:
    """The bead bookkeeping of one scene built by [build_xml][ioda.tasks.pour.model.build_xml].

    The cup's pose is read from the scene: ``qpos[:3]`` is its position, ``qpos[3]`` its
    roll, and each bead is a free joint after them.

    Args:
        model: the scene's model (freezing edits its contact and damping fields).
        data: the scene's data.
        layout: the layout the scene was built from.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, layout: PourLayout):
        self.model, self.data, self.layout = model, data, layout
        bins = [model.body(f"bin{i}").id for i in range(len(layout.bin_x))]
        self._scale_tare = model.body_subtreemass[bins] * -model.opt.gravity[2]
        self.geoms = np.array([model.geom(f"bead{i}").id for i in range(layout.n_beads)], dtype=int)
        """MuJoCo ids of the bead geoms."""
        self.bodies = np.array([model.body(f"bead{i}").id for i in range(layout.n_beads)], dtype=int)
        """MuJoCo ids of the bead bodies."""
        self.frozen = np.zeros(layout.n_beads, dtype=bool)
        """Which beads are frozen where they came to rest."""
        self._rest = np.zeros(layout.n_beads, dtype=int)

    @property
    def n_bins(self) -> int:
        """Number of bins (flowers)."""
        return len(self.layout.bin_x)

    def positions(self) -> np.ndarray:
        """Bead centres in the world frame, ``(n_beads, 3)``."""
        return self.data.qpos[4:].reshape(-1, 7)[:, :3].copy()

    def in_cup_mask(self) -> np.ndarray:
        """Which beads are inside the cup's inner volume (up to one radius above the rim)."""
        lay = self.layout
        rel = self.positions() - self.data.qpos[:3]
        roll = float(self.data.qpos[3])
        c, s = np.cos(roll), np.sin(roll)
        y_cup = c * rel[:, 1] + s * rel[:, 2]
        z_cup = -s * rel[:, 1] + c * rel[:, 2]
        a, h = lay.cup_half_width, lay.cup_height / 2
        return (
            (np.abs(rel[:, 0]) < a)
            & (np.abs(y_cup) < a)
            & (z_cup > -h - lay.bead_radius)
            & (z_cup < h + lay.bead_radius)
        )

    def in_bins(self) -> np.ndarray:
        """Bin index of each bead, or -1 for beads in no bin, ``(n_beads,)``."""
        lay = self.layout
        pos = self.positions()
        hx, hy = lay.bin_half_size
        idx = np.full(len(pos), -1)
        inside_y = np.abs(pos[:, 1] - lay.bin_y) < hy
        low = pos[:, 2] < lay.bin_height + lay.bead_radius
        for i, x in enumerate(lay.bin_x):
            idx[(np.abs(pos[:, 0] - x) < hx) & inside_y & low] = i
        return idx

    def bin_masses_g(self) -> np.ndarray:
        """Counted bead mass in each bin (g)."""
        counts = np.bincount(self.in_bins() + 1, minlength=self.n_bins + 1)[1:]
        return counts * self.layout.bead_mass * 1000.0

    def scale_readings_g(self) -> np.ndarray:
        """Each bin's scale: vertical force-sensor reading minus the empty bin, in grams.

        Frozen beads no longer press on the bin; their mass is added to the reading of the
        bin they lie in.
        """
        fz = self.data.sensordata.reshape(-1, 3)[:, 2]
        reading = (fz - self._scale_tare) / -self.model.opt.gravity[2] * 1000.0
        if self.frozen.any():
            where = self.in_bins()[self.frozen]
            counts = np.bincount(where[where >= 0], minlength=self.n_bins)
            reading = reading + counts * self.layout.bead_mass * 1000.0
        return reading

    def lost(self) -> int:
        """Beads resting on the floor: not in the cup, not in a bin."""
        on_floor = self.positions()[:, 2] < 2 * self.layout.bead_radius
        return int(np.sum(on_floor & ~self.in_cup_mask() & (self.in_bins() < 0)))

    def place(self, rng: np.random.Generator) -> None:
        """Put the beads on their grid in the cup (at its current pose), jittered by ``rng``."""
        lay = self.layout
        jitter = 0.45 * (lay.spacing - 2 * lay.bead_radius)
        local = lay.bead_grid() + rng.uniform(-jitter, jitter, size=(lay.n_beads, 3))
        roll = float(self.data.qpos[3])
        c, s = np.cos(roll), np.sin(roll)
        rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        beads = self.data.qpos[4:].reshape(-1, 7)
        beads[:, :3] = local @ rot.T + self.data.qpos[:3]
        beads[:, 3:] = [1.0, 0.0, 0.0, 0.0]

    def freeze_resting(self) -> None:
        """Freeze the beads that have lain on a bin's floor or the ground for REST_STEPS steps.

        Spheres roll on without rolling friction; a bead rolling on a bin's floor or on the
        ground cannot leave it (the walls are 8 cm high), so it is frozen too.
        """
        lay = self.layout
        vel = self.data.qvel[4:].reshape(-1, 6)[:, :3]
        low = self.positions()[:, 2] < lay.bin_wall + 2.5 * lay.bead_radius  # not stacked
        resting = low & (np.abs(vel[:, 2]) < REST_SPEED) & ~self.frozen
        self._rest = np.where(resting, self._rest + 1, 0)
        new = self._rest >= REST_STEPS
        if not new.any():
            return
        for field in ("geom_contype", "geom_conaffinity"):
            getattr(self.model, field)[self.geoms[new]] = 0
        for field in ("body_contype", "body_conaffinity"):  # the broadphase's filter
            getattr(self.model, field)[self.bodies[new]] = 0
        self.model.dof_damping[4:].reshape(-1, 6)[new] = FROZEN_DAMPING
        self.data.qvel[4:].reshape(-1, 6)[new] = 0.0
        self.frozen |= new

    def thaw(self) -> None:
        """Make every bead live again (on reset)."""
        if self.frozen.any():
            for field in ("geom_contype", "geom_conaffinity"):
                getattr(self.model, field)[self.geoms] = 1
            for field in ("body_contype", "body_conaffinity"):
                getattr(self.model, field)[self.bodies] = 1
            self.model.dof_damping[4:] = 0.0
        self.frozen[:] = False
        self._rest[:] = 0
