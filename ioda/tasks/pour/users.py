"""Simulated users of the flower-watering study: they drive the wrist roll, the policy the rest.

There are no human participants here. Two simulated users stand in for the paper's two
extremes of how people plan their pours:

* `ExpectationUser` plans *from the familiarisation phase*: it takes from the bed carry
  in D when the cup will be over each flower and executes the plan open-loop in time. It
  is the user the paper's hypotheses are about: its pours land where it expects only while
  the robot moves as it did in D.
* `ReactiveUser` *watches*: it rolls to pour when the cup is over the next bin, holds
  the angle while beads flow, tips further when they stop, and rolls back when that bin's
  scale shows its share or the cup has moved off the bin.

Both return a roll-rate command ``(1,)`` in ``[-1, 1]`` (action axis 3), act on what they
perceived ``lag_steps`` steps ago (the roll they feel as well as what they see), and
add Gaussian ``noise`` (std, action units) to each command.

Neither user knows the beads' ballistic drift (a bead leaves the cup with the cup's speed and
falls for about 0.2 s) or the STOP rule: those are what the robot's behaviour teaches a
person during a trial, and the paper studies one-shot trials.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from ioda.core.episode import User
from ioda.core.validation import IODAError
from ioda.tasks.pour.env import CONTROL_DT, MAX_ROLL_RATE
from ioda.tasks.pour.model import BIN_TARGET_G, BIN_X

STEP_DEG = np.degrees(MAX_ROLL_RATE * CONTROL_DT)  # roll per step at a full command (4.3 deg)


class PourUser(User):
    """Shared machinery: reaction delay, noise, and a roll-angle tracker.

    Args:
        noise: std of the Gaussian noise added to each command (action units).
        lag_steps: the user acts on the observation and info from this many steps ago.
        rng: random generator for the noise.
    """

    def __init__(self, noise: float = 0.0, lag_steps: int = 0, tip: float = 1.0,
                 rng: np.random.Generator | None = None):
        if tip not in (1, -1, 1.0, -1.0):
            raise IODAError(f"tip must be +1 (mouth toward -y) or -1 (toward +y), got {tip!r}")
        if not noise >= 0:
            raise IODAError(f"noise must be a non-negative std, got {noise!r}")
        if not isinstance(lag_steps, int | np.integer) or lag_steps < 0:
            raise IODAError(f"lag_steps must be a non-negative integer, got {lag_steps!r}")
        self.noise, self.lag_steps, self.tip = float(noise), int(lag_steps), float(tip)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.reset()

    def reset(self) -> None:
        """Forget the trial (call after the env's reset)."""
        self._seen: deque[tuple[int, np.ndarray, dict]] = deque(maxlen=self.lag_steps + 1)
        self._step = 0

    def act(self, obs, info: dict[str, Any]) -> np.ndarray:
        """The roll-rate command ``(1,)`` in ``[-1, 1]`` for this step."""
        self._seen.append((self._step, np.asarray(obs, dtype=np.float64).reshape(-1), info))
        self._step += 1
        step, seen_obs, seen_info = self._seen[0]  # the oldest kept: lag_steps steps ago
        # Subclasses think in "pour angle" (>= 0 tips toward the chosen side).
        command = self.tip * self._command(step, self.tip * float(np.degrees(seen_obs[3])), seen_info)
        if self.noise:
            command += self.rng.normal(0.0, self.noise)
        return np.clip(np.array([command], dtype=np.float64), -1.0, 1.0)

    def _command(self, step: int, roll_deg: float, info: dict[str, Any]) -> float:
        """The command (in pour-angle direction) from what was seen at ``step``."""
        raise NotImplementedError

    def _track(self, target_deg: float, roll_deg: float, speed: float) -> float:
        """Roll toward ``target_deg``, at most ``speed`` (fraction of full rate).

        The gain falls with the reaction delay so that a late-seen roll does not make the
        user oscillate around the target.
        """
        gain = 1.0 / (1 + self.lag_steps)
        return float(np.clip(gain * (target_deg - roll_deg) / STEP_DEG, -speed, speed))


class ExpectationUser(PourUser):
    """Plan the pours from the bed carry in D and execute the plan open-loop in time.

    The plan: flower ``i`` is poured during a window of ``pour_s`` seconds centred on
    ``crossing_times[i] - lead_s`` (when the cup crossed the bin's x in D), at the angle
    ``pour_deg + i * pour_step_deg`` (a cup must tip further as it empties). Between
    windows the cup goes back toward ``hold_deg`` (level by default), as far as the roll
    speed allows before the next window, and it starts level: where D's timing asks for
    more roll than the wrist can reach, the user rolls at full ``speed`` and catches up.
    The angle it actually holds is tracked from the (delayed) roll it feels.

    Args:
        crossing_times: when the cup was over each bin in the familiar carry (s).
        pour_deg: roll of the first pour (deg).
        pour_step_deg: extra roll of each later pour (deg).
        pour_s: time at the pour angle per flower (s), the user's idea of what pours 68 g.
        hold_deg: roll the user returns to between pours (deg).
        speed: roll speed toward and away from the pour angle (fraction of the full rate).
        lead_s: how much earlier than the crossing each window is centred (s).
        noise: std of the command noise (see `PourUser`).
        lag_steps: steps between seeing and acting (see `PourUser`).
        rng: random generator of the noise.

    Example:
        >>> user = ExpectationUser([0.3, 0.9], pour_deg=80.0)
        >>> user.planned_roll(np.array([0.0, 0.3, 0.6, 0.9])).round(1).tolist()
        [0.0, 25.8, 51.6, 77.3]
    """

    def __init__(self, crossing_times: Sequence[float], pour_deg: float = 86.0,
                 pour_step_deg: float = 2.5, pour_s: float = 0.4, hold_deg: float = 0.0,
                 speed: float = 1.0, lead_s: float = 0.0, noise: float = 0.0,
                 lag_steps: int = 0, tip: float = 1.0, rng: np.random.Generator | None = None):
        times = np.asarray(crossing_times, dtype=np.float64).ravel()
        if len(times) == 0 or not np.isfinite(times).all():
            raise IODAError(f"crossing_times must be finite times, one per bin, got {times}")
        if not 0 < speed <= 1:
            raise IODAError(f"speed must be in (0, 1], got {speed!r}")
        if not pour_s > 0:
            raise IODAError(f"pour_s must be > 0, got {pour_s!r}")
        self.crossing_times = times
        self.angles = pour_deg + pour_step_deg * np.arange(len(times))
        centre = times - lead_s
        self.windows = np.stack([centre - pour_s / 2, centre + pour_s / 2], axis=1)
        self.hold_deg, self.speed = float(hold_deg), float(speed)
        self.rate_deg = speed * np.degrees(MAX_ROLL_RATE)  # deg/s
        super().__init__(noise, lag_steps, tip, rng)

    def planned_roll(self, t) -> np.ndarray:
        """The planned roll (deg) at times ``t`` (s): the slowest plan that meets every window."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))[:, None]
        start, end = self.windows[:, 0], self.windows[:, 1]
        dist = np.maximum(np.maximum(start - t, t - end), 0.0)  # time to the nearest window
        need = self.angles - self.rate_deg * dist  # what each window asks for at t
        plan = np.maximum(self.hold_deg, need.max(axis=1))
        return np.minimum(plan, self.rate_deg * t[:, 0])  # starts level

    def _command(self, step: int, roll_deg: float, info: dict[str, Any]) -> float:
        t = step * CONTROL_DT
        now, nxt = self.planned_roll([t, t + CONTROL_DT])
        feedforward = (nxt - now) / STEP_DEG
        return float(np.clip(feedforward + self._track(now, roll_deg, 1.0), -self.speed, self.speed))


class ReactiveUser(PourUser):
    """Watch the cup and the scales: pour over each bin in turn until it has its share.

    For the next bin not yet done: once the cup is over it (within ``over_frac`` of the
    bin's half-width), roll at full ``speed`` to the angle where beads are expected to
    flow, then hold the angle while beads leave the cup and tip further at ``seek_speed``
    while they do not. When the bin's reading reaches ``target_g - anticipate_g`` or the cup
    has left the bin, roll back by ``back_deg`` from the angle where beads last flowed, and
    move on to the next bin; a bin the cup passes before the user could pour is skipped.

    Args:
        bin_x: bin centres along x (m), in the order the cup passes them.
        bin_half: inner half-width of a bin along x (m).
        target_g: each bin's share (g).
        anticipate_g: stop this much short of ``target_g`` for the beads still falling (g).
        flow_deg: roll at which the user expects the first beads to leave (deg).
        back_deg: how far the user rolls back after each pour (deg).
        hold_deg: roll before the first pour (deg), level by default.
        speed: roll speed toward a pour or back (fraction of the full rate).
        seek_speed: roll speed while tipping further for beads to flow.
        over_frac: how deep over a bin (fraction of ``bin_half``) the cup must be to pour.
        reading: info key of the bins' readings: ``"bin_mass_g"`` (counted) or ``"scale_g"``.
        direction: +1 when the cup travels toward +x, -1 toward -x.
        noise: std of the command noise (see `PourUser`).
        lag_steps: steps between seeing and acting (see `PourUser`).
        rng: random generator of the noise.
    """

    def __init__(self, bin_x: Sequence[float] = BIN_X, bin_half: float = 0.08,
                 target_g: float = BIN_TARGET_G, anticipate_g: float = 10.0,
                 flow_deg: float = 80.0, back_deg: float = 15.0, hold_deg: float = 0.0,
                 speed: float = 1.0, seek_speed: float = 0.2, over_frac: float = 0.75,
                 reading: str = "bin_mass_g", direction: float = 1.0, noise: float = 0.0,
                 lag_steps: int = 0, tip: float = 1.0, rng: np.random.Generator | None = None):
        if reading not in ("bin_mass_g", "scale_g"):
            raise IODAError(f"reading={reading!r} is unknown: use 'bin_mass_g' or 'scale_g'")
        if direction not in (1, -1, 1.0, -1.0):
            raise IODAError(f"direction must be +1 or -1, got {direction!r}")
        for name, value in (("speed", speed), ("seek_speed", seek_speed), ("over_frac", over_frac)):
            if not 0 < value <= 1:
                raise IODAError(f"{name} must be in (0, 1], got {value!r}")
        order = np.argsort(np.asarray(bin_x, dtype=float) * direction)
        self.bins = [int(i) for i in order]
        self.bin_x = np.asarray(bin_x, dtype=np.float64)
        self.bin_half, self.target_g, self.anticipate_g = bin_half, target_g, anticipate_g
        self.flow_deg0, self.back_deg, self.hold_deg = flow_deg, back_deg, hold_deg
        self.speed, self.seek_speed, self.over_frac = speed, seek_speed, over_frac
        self.reading, self.direction = reading, float(direction)
        super().__init__(noise, lag_steps, tip, rng)

    def reset(self) -> None:
        """Forget the trial: no bin done, the first pour not yet found."""
        super().reset()
        self.next_bin = 0  # position in self.bins
        self.pouring = False
        self.flow_deg = self.flow_deg0  # updated to where beads last flowed
        self.ready_deg = self.hold_deg
        self.poured_bins: list[int] = []
        self.skipped_bins: list[int] = []

    @property
    def done(self) -> bool:
        """Whether every bin has been poured or skipped."""
        return self.next_bin >= len(self.bins)

    def _command(self, step: int, roll_deg: float, info: dict[str, Any]) -> float:
        roll = roll_deg
        if self.done:
            return self._track(0.0, roll, self.speed)
        i = self.bins[self.next_bin]
        x = float(info["cup_pos"][0])
        offset = self.direction * (x - self.bin_x[i])  # > 0: ahead of the bin centre
        reading = float(np.asarray(info[self.reading])[i])
        full = reading >= self.target_g - self.anticipate_g
        if self.pouring:
            if info["spilling"]:
                self.flow_deg = roll
            if full or abs(offset) > self.bin_half:
                self._finish(poured=True)
                return self._track(self.ready_deg, roll, self.speed)
            if info["spilling"]:
                return 0.0  # beads flow: hold the angle
            if roll < self.flow_deg:
                return self._track(self.flow_deg, roll, self.speed)
            return self.seek_speed  # tip further until they flow
        if abs(offset) < self.over_frac * self.bin_half and not full:
            self.pouring = True
            return self._track(self.flow_deg, roll, self.speed)
        if offset > self.bin_half or full:  # passed (or already full): skip it
            self._finish(poured=False)
        return self._track(self.ready_deg, roll, self.speed)

    def _finish(self, poured: bool) -> None:
        i = self.bins[self.next_bin]
        (self.poured_bins if poured else self.skipped_bins).append(i)
        if poured:
            self.ready_deg = max(self.hold_deg, self.flow_deg - self.back_deg)
        self.pouring = False
        self.next_bin += 1
