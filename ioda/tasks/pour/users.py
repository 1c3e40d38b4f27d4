"""Simulated users of the flower-watering study: they drive the wrist roll, the policy the rest.

There are no human participants here. Two simulated users stand in for the paper's two
extremes of how people plan their pours:

* [ExpectationUser][ioda.tasks.pour.users.ExpectationUser] plans *from the familiarisation
  phase*: it takes from the bed carry it watched when the cup will be over each flower and
  executes the plan open-loop in time. It is the user the paper's hypotheses are about: its
  pours land where it expects only while the robot moves as it did in D.
* [ReactiveUser][ioda.tasks.pour.users.ReactiveUser] *watches*: it rolls to pour when the
  cup is over a bin, holds the angle while beads flow, tips further when they stop, and
  rolls back when that bin's scale shows its share or the cup has moved off the bin.

The study's observed strategies are options of these two (presets in ``conf/user``):
``expectation_wait`` is the STOP participant who learned to wait (``wait_for_robot``: it
pours each flower for as long as it planned, then does not start the next pour before the
cup has come as far as it had in the watched carry); ``reactive_late`` is the RL
participant who waited until the cup was almost at the end of the bed and poured while the
robot moved back (``start_x`` and ``order="any"``). ``expectation_upright`` and
``reactive_upright`` set the cup upright between flowers (``hold_deg=0``; ``back_deg``
past any pour angle) where the paper's two hold it tilted: between pours the cup then
passes through rolls D knows, where the unaltered policy carries as in D, and a detector
that flags those states too (``always``) takes the policy's own correction away.

Every user returns a roll-rate command ``(1,)`` in ``[-1, 1]`` (action axis 3), acts on
what it perceived ``lag_steps`` steps ago (the roll it feels as well as what it sees), adds
Gaussian ``noise`` (std, action units) to each command, and never drives the roll past
``max_roll_deg`` (the task's severity level). Like a person, it knows what it has commanded
since: it judges its roll as the roll it felt plus the commands it has given in between.

Neither user knows the STOP rule or what the policy does with a tilted cup: those are what
the robot's behaviour teaches a person during a trial, and the paper studies one-shot
trials.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from ioda.core.episode import User
from ioda.core.errors import IODAError
from ioda.core.validation import check_int
from ioda.tasks.pour.env import CONTROL_DT, MAX_ROLL_RATE
from ioda.tasks.pour.model import BIN_TARGET_G, BIN_X

STEP_DEG = float(np.degrees(MAX_ROLL_RATE * CONTROL_DT))  # roll per step at a full command (4.3 deg)
ORDERS = ("pass", "any")


class PourUser(User):
    """Shared machinery: reaction delay, noise, the tip direction and the largest roll.

    Args:
        noise: std of the Gaussian noise added to each command (action units).
        lag_steps: the user acts on the observation and info from this many steps ago.
        tip: +1 tips the cup mouth toward -y, -1 toward +y.
        max_roll_deg: the largest roll the user drives (deg); None: as far as it needs.
        rng: random generator for the noise.
    """

    def __init__(self, noise: float = 0.0, lag_steps: int = 0, tip: float = 1.0,
                 max_roll_deg: float | None = None, rng: np.random.Generator | None = None):
        if tip not in (1, -1, 1.0, -1.0):
            raise IODAError(f"tip must be +1 (mouth toward -y) or -1 (toward +y), got {tip!r}")
        if not noise >= 0:
            raise IODAError(f"noise must be a non-negative std, got {noise!r}")
        lag_steps = check_int("lag_steps", lag_steps, low=0)
        if max_roll_deg is not None and not 0 < max_roll_deg <= 150:
            raise IODAError(f"max_roll_deg must be in (0, 150] deg or None, got {max_roll_deg!r}")
        self.noise, self.lag_steps, self.tip = float(noise), int(lag_steps), float(tip)
        self.max_roll_deg = None if max_roll_deg is None else float(max_roll_deg)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.reset()

    def reset(self) -> None:
        """Forget the trial (call after the env's reset)."""
        self._seen: deque[tuple[int, np.ndarray, dict]] = deque(maxlen=self.lag_steps + 1)
        self._sent: deque[float] = deque(maxlen=self.lag_steps)  # own commands not yet felt
        self._step = 0

    def act(self, obs, info: dict[str, Any]) -> np.ndarray:
        """The roll-rate command ``(1,)`` in ``[-1, 1]`` for this step."""
        self._seen.append((self._step, np.asarray(obs, dtype=np.float64).reshape(-1), info))
        self._step += 1
        step, seen_obs, seen_info = self._seen[0]  # the oldest kept: lag_steps steps ago
        # Subclasses think in "pour angle" (>= 0 tips toward the chosen side): the roll felt
        # lag_steps ago plus what the user has commanded since.
        felt = self.tip * float(np.degrees(seen_obs[3]))
        roll = felt + STEP_DEG * sum(list(self._sent)[len(self._sent) - (len(self._seen) - 1):])
        command = self._command(step, roll, seen_info)
        if self.max_roll_deg is not None:
            command = min(command, self._track(self.max_roll_deg, roll, 1.0))
        command = float(np.clip(command, -1.0, 1.0))
        if self.lag_steps:
            self._sent.append(command)
        command *= self.tip
        if self.noise:
            command += self.rng.normal(0.0, self.noise)
        return np.clip(np.array([command], dtype=np.float64), -1.0, 1.0)

    def _command(self, step: int, roll_deg: float, info: dict[str, Any]) -> float:
        """The command (in pour-angle direction) from what was seen at ``step``."""
        raise NotImplementedError

    def _track(self, target_deg: float, roll_deg: float, speed: float) -> float:
        """Roll toward ``target_deg``, at most ``speed`` (fraction of full rate).

        Half the remaining angle per step: the noise and the roll's servo lag that the
        user's estimate misses are corrected once felt, without oscillation.
        """
        return float(np.clip(0.5 * (target_deg - roll_deg) / STEP_DEG, -speed, speed))


class ExpectationUser(PourUser):
    """Plan the pours from the watched bed carry and execute the plan open-loop in time.

    The plan: flower ``i`` is poured during a window of ``pour_s`` seconds centred on
    ``crossing_times[i] - lead_s`` (when the cup crossed the bin's x in the watched carry),
    at the angle ``pour_deg + i * pour_step_deg`` (a cup must tip further as it empties).
    Between windows the cup goes back toward ``hold_deg``, as far as the roll speed allows
    before the next window; it starts level and goes level after the last pour. The angle
    it actually holds is tracked from the (delayed) roll it feels.

    With ``wait_for_robot`` (the STOP participant who learned to wait), the plan's clock
    runs in real time through a pour, but the user does not begin rolling toward the next
    flower before the cup has come as far along x as it had at that moment of the watched
    carry (``carry_t``, ``carry_x``): a robot that stops makes it wait, not pour early.

    Args:
        crossing_times: when the cup was over each bin in the watched carry (s).
        pour_deg: roll of the first pour (deg).
        pour_step_deg: extra roll of each later pour (deg).
        pour_s: time at the pour angle per flower (s), the user's idea of what pours 68 g.
        hold_deg: roll the user returns to between pours (deg).
        speed: roll speed toward and away from the pour angle (fraction of the full rate).
        lead_s: how much earlier than the crossing each window is centred (s).
        wait_for_robot: gate each pour on the cup's progress along the bed.
        carry_t: times of the watched carry (s), for ``wait_for_robot``.
        carry_x: the cup's x at those times (m), for ``wait_for_robot``.
        noise: std of the command noise (see [PourUser][ioda.tasks.pour.users.PourUser]).
        lag_steps: steps between seeing and acting.
        tip: the tip direction (+1 or -1).
        max_roll_deg: the largest roll the user drives (deg).
        rng: random generator of the noise.

    Example:
        >>> user = ExpectationUser([0.3, 0.9], pour_deg=80.0)
        >>> user.planned_roll(np.array([0.0, 0.3, 0.6, 0.9])).round(1).tolist()
        [0.0, 25.8, 51.6, 77.3]
    """

    def __init__(self, crossing_times: Sequence[float], pour_deg: float = 86.0,
                 pour_step_deg: float = 2.5, pour_s: float = 0.4, hold_deg: float = 0.0,
                 speed: float = 1.0, lead_s: float = 0.0, wait_for_robot: bool = False,
                 carry_t: Sequence[float] | None = None, carry_x: Sequence[float] | None = None,
                 noise: float = 0.0, lag_steps: int = 0, tip: float = 1.0,
                 max_roll_deg: float | None = None, rng: np.random.Generator | None = None):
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
        # When the roll has to leave hold_deg to reach window i in time.
        self.gates = self.windows[:, 0] - np.maximum(self.angles - hold_deg, 0) / self.rate_deg
        self.wait_for_robot = bool(wait_for_robot)
        if self.wait_for_robot:
            if carry_t is None or carry_x is None or len(carry_t) != len(carry_x) or len(carry_t) < 2:
                raise IODAError("wait_for_robot needs the watched carry: carry_t and carry_x of "
                                "equal length (at least 2)")
            self.carry_t = np.asarray(carry_t, dtype=np.float64)
            self.carry_x = np.maximum.accumulate(np.asarray(carry_x, dtype=np.float64))
        super().__init__(noise, lag_steps, tip, max_roll_deg, rng)

    def reset(self) -> None:
        """Forget the trial: the plan's clock back to 0."""
        super().reset()
        self.clock, self._clock_step, self._held = 0.0, 0, False

    def planned_roll(self, t) -> np.ndarray:
        """The planned roll (deg) at times ``t`` (s): the slowest plan that meets every window.

        Between the pours the cup waits at ``hold_deg``; after the last one it goes level.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))[:, None]
        start, end = self.windows[:, 0], self.windows[:, 1]
        dist = np.maximum(np.maximum(start - t, t - end), 0.0)  # time to the nearest window
        need = self.angles - self.rate_deg * dist  # what each window asks for at t
        hold = np.where(t[:, 0] <= end[-1], self.hold_deg, 0.0)
        plan = np.maximum(hold, need.max(axis=1))
        return np.minimum(plan, self.rate_deg * t[:, 0])  # starts level

    def progress_time(self, x: float) -> float:
        """When the watched carry's cup first reached ``x`` (s); its end if it never did."""
        if x >= self.carry_x[-1]:
            return float(self.carry_t[-1])
        return float(np.interp(x, self.carry_x, self.carry_t))

    def _command(self, step: int, roll_deg: float, info: dict[str, Any]) -> float:
        t = self._gated_clock(step, info) if self.wait_for_robot else step * CONTROL_DT
        held = self.wait_for_robot and self._held
        now, nxt = self.planned_roll([t, t if held else t + CONTROL_DT])
        feedforward = (nxt - now) / STEP_DEG
        return float(np.clip(feedforward + self._track(now, roll_deg, 1.0), -self.speed, self.speed))

    def _gated_clock(self, step: int, info: dict[str, Any]) -> float:
        """The plan's clock: real time, held short of the next pour's gate until the cup is there."""
        progress = self.progress_time(float(info["cup_pos"][0]))
        advance = (step - self._clock_step) * CONTROL_DT
        self._clock_step = step
        t, self._held = self.clock + advance, False
        for gate in self.gates:
            if self.clock < gate <= t + CONTROL_DT and progress < gate:
                t, self._held = min(t, gate - 1e-9), True
                break
        self.clock = t
        return t


class ReactiveUser(PourUser):
    """Watch the cup and the scales: pour over each bin until it has its share.

    With ``order="pass"`` (the default) the user pours the bins in the order the cup passes
    them: once the cup is over the next bin not yet done (within ``over_frac`` of the bin's
    half-width), it rolls at full ``speed`` to the angle where beads are expected to flow,
    holds the angle while beads leave the cup and tips further at ``seek_speed`` while they
    do not. When the bin's reading reaches ``target_g - anticipate_g`` or the cup has left
    the bin, it rolls back by ``back_deg`` from the angle where beads last flowed and moves
    on; a bin the cup passes before the user could pour is skipped. With ``order="any"`` it
    pours into whichever bin the cup is over that still lacks its share, whichever way the
    cup moves. Nothing is poured before the cup's x has reached ``start_x`` (the RL
    participant who waited until the end of the bed).

    While beads flow, the user watches the stream: it tips back at ``seek_speed`` when
    more than ``stream`` beads leave the cup in a step, and holds otherwise. A bin counts
    as done once its scale, or the beads the user saw leave the cup since it began
    pouring there (``bead_g`` each), reach ``target_g - anticipate_g``.

    Args:
        bin_x: bin centres along x (m).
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
        order: ``"pass"`` (bins in passing order, passed ones skipped) or ``"any"``.
        start_x: the user pours only once the cup's x has reached this (m); None: at once.
        stream: the most beads per step the user lets flow before tipping back.
        bead_g: the mass of one bead (g), to judge the outflow.
        noise: std of the command noise (see [PourUser][ioda.tasks.pour.users.PourUser]).
        lag_steps: steps between seeing and acting.
        tip: the tip direction (+1 or -1).
        max_roll_deg: the largest roll the user drives (deg).
        rng: random generator of the noise.
    """

    def __init__(self, bin_x: Sequence[float] = BIN_X, bin_half: float = 0.08,
                 target_g: float = BIN_TARGET_G, anticipate_g: float = 10.0,
                 flow_deg: float = 80.0, back_deg: float = 15.0, hold_deg: float = 0.0,
                 speed: float = 1.0, seek_speed: float = 0.2, over_frac: float = 0.75,
                 reading: str = "bin_mass_g", direction: float = 1.0, order: str = "pass",
                 start_x: float | None = None, stream: float = 2.0, bead_g: float = 2.0,
                 noise: float = 0.0, lag_steps: int = 0,
                 tip: float = 1.0, max_roll_deg: float | None = None,
                 rng: np.random.Generator | None = None):
        if reading not in ("bin_mass_g", "scale_g"):
            raise IODAError(f"reading={reading!r} is unknown: use 'bin_mass_g' or 'scale_g'")
        if order not in ORDERS:
            raise IODAError(f"order={order!r} is unknown: use one of {', '.join(ORDERS)}")
        if direction not in (1, -1, 1.0, -1.0):
            raise IODAError(f"direction must be +1 or -1, got {direction!r}")
        for name, value in (("speed", speed), ("seek_speed", seek_speed), ("over_frac", over_frac)):
            if not 0 < value <= 1:
                raise IODAError(f"{name} must be in (0, 1], got {value!r}")
        order_idx = np.argsort(np.asarray(bin_x, dtype=float) * direction)
        self.bins = [int(i) for i in order_idx]
        self.bin_x = np.asarray(bin_x, dtype=np.float64)
        self.bin_half, self.target_g, self.anticipate_g = bin_half, target_g, anticipate_g
        self.flow_deg0, self.back_deg, self.hold_deg = flow_deg, back_deg, hold_deg
        self.speed, self.seek_speed, self.over_frac = speed, seek_speed, over_frac
        self.reading, self.direction, self.order = reading, float(direction), order
        self.start_x = None if start_x is None else float(start_x)
        if not stream > 0 or not bead_g > 0:
            raise IODAError(f"stream and bead_g must be > 0, got {stream!r} and {bead_g!r}")
        self.stream, self.bead_g = float(stream), float(bead_g)
        super().__init__(noise, lag_steps, tip, max_roll_deg, rng)

    def reset(self) -> None:
        """Forget the trial: no bin done, the first pour not yet found."""
        super().reset()
        self.next_bin = 0  # position in self.bins (order="pass")
        self.current: int | None = None  # the bin being poured
        self.started = self.start_x is None
        self.flow_deg = self.flow_deg0  # updated to where beads last flowed
        self.ready_deg = self.hold_deg
        self.poured_bins: list[int] = []
        self.skipped_bins: list[int] = []
        self._in_cup: int | None = None  # beads in the cup at the last step seen
        self._at_start = 0  # beads in the cup when this bin's pour began

    @property
    def pouring(self) -> bool:
        """Whether the user is pouring into a bin now."""
        return self.current is not None

    @property
    def done(self) -> bool:
        """Whether every bin has been poured or skipped (``order="pass"``)."""
        return self.next_bin >= len(self.bins)

    def _command(self, step: int, roll_deg: float, info: dict[str, Any]) -> float:
        x = float(info["cup_pos"][0])
        in_cup = int(info["beads_in_cup"])
        outflow = 0 if self._in_cup is None else max(self._in_cup - in_cup, 0)
        self._in_cup = in_cup
        self.started = self.started or self.direction * (x - self.start_x) >= 0
        readings = np.asarray(info[self.reading], dtype=np.float64)
        full = readings >= self.target_g - self.anticipate_g
        if self.current is not None:
            i = self.current
            if outflow:
                self.flow_deg = roll_deg
            seen_g = (self._at_start - in_cup) * self.bead_g
            if (full[i] or seen_g >= self.target_g - self.anticipate_g
                    or abs(x - self.bin_x[i]) > self.bin_half):
                self._finish(poured=True)
                return self._track(self.ready_deg, roll_deg, self.speed)
            if outflow > self.stream:
                return -self.speed  # a heavy stream: tip back
            if outflow:
                return 0.0  # beads flow: hold the angle
            if roll_deg < self.flow_deg:
                return self._track(self.flow_deg, roll_deg, self.speed)
            return self.seek_speed  # tip further until they flow
        target = self._next_target(x, full) if self.started else None
        if target is not None:
            self.current, self._at_start = target, in_cup
            return self._track(self.flow_deg, roll_deg, self.speed)
        return self._track(0.0 if self.order == "pass" and self.done else self.ready_deg,
                           roll_deg, self.speed)

    def _next_target(self, x: float, full: np.ndarray) -> int | None:
        """The bin to start pouring into now, if any (skips bins passed in ``pass`` order)."""
        over = np.abs(x - self.bin_x) < self.over_frac * self.bin_half
        if self.order == "any":
            candidates = np.flatnonzero(over & ~full)
            return int(candidates[0]) if len(candidates) else None
        while not self.done:
            i = self.bins[self.next_bin]
            offset = self.direction * (x - self.bin_x[i])  # > 0: ahead of the bin centre
            if over[i] and not full[i]:
                return i
            if offset > self.bin_half or full[i]:  # passed (or already full): skip it
                self.skipped_bins.append(i)
                self.next_bin += 1
                continue
            return None
        return None

    def _finish(self, poured: bool) -> None:
        i = self.current
        (self.poured_bins if poured else self.skipped_bins).append(i)
        if poured:
            self.ready_deg = max(self.hold_deg, self.flow_deg - self.back_deg)
        self.current = None
        if self.order == "pass" and not self.done and self.bins[self.next_bin] == i:
            self.next_bin += 1
