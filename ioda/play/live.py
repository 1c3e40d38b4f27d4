"""A person at the controls: a [ioda.User][] whose ``act`` waits for the next control tick.

The live loop is the ordinary one, [ioda.run_episode][], over
``PartitionedControl(StampedEnv(env), controller)``. Per step:

```
act(obs):      wait until the tick (taking key events as they arrive), read the device
env.step(u):   the controller fills the robot's axes (IODA under `ioda`), the env steps;
               StampedEnv notes when the action reached the env
observe(obs):  latency of each key event = that time - the event's arrival; draw the frame
```

The scene (an expensive MuJoCo picture) is redrawn only while it leaves the next tick on
time (at most ``max_skip`` steps in a row are shown with the previous picture); the panel
is redrawn every step. [LiveStats][ioda.play.live.LiveStats] sums up the achieved rate
and the latency.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from ioda.core.episode import Episode, User
from ioda.core.errors import IODAError
from ioda.core.task import Trial
from ioda.core.validation import check_int
from ioda.play.views import View
from ioda.play.window import ACCENT, DIM, Window

log = logging.getLogger("ioda.play")
CATCH_UP = 0.25  # seconds a late loop may fall behind its schedule and still catch up


class Restart(Exception):
    """The person asked to restart the episode."""


class Quit(Exception):
    """The person asked to quit."""


class Finish(Exception):
    """The person asked to end a screen that may end early (practice)."""


class StampedEnv(gym.Wrapper):
    """Notes ``stepped_at``, the ``time.perf_counter()`` at which each action reached the env."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.stepped_at = float("nan")

    def step(self, action):
        self.stepped_at = time.perf_counter()
        return self.env.step(action)


@dataclass(frozen=True)
class Pacing:
    """How the live loop keeps time.

    Attributes:
        rate_hz: control steps per second.
        realtime: wait for each tick; False steps as fast as possible (replays, tests).
        scene_every: without realtime, draw the scene every this many steps.
        max_skip: with realtime, the most steps in a row shown with an old scene.
        video_every: capture a video frame every this many steps (0: no video).
        video_scale: the video's size, a fraction of the window's.
    """

    rate_hz: float
    realtime: bool = True
    scene_every: int = 1
    max_skip: int = 10
    video_every: int = 2
    video_scale: float = 0.5

    def __post_init__(self):
        if not self.rate_hz > 0:
            raise IODAError(f"window.rate_hz={self.rate_hz!r} must be > 0 (steps per second)")
        for name in ("scene_every", "max_skip"):
            check_int(f"window.{name}", getattr(self, name), low=1)
        if not 0 < self.video_scale <= 1:
            raise IODAError(f"window.video_scale={self.video_scale!r} must be in (0, 1]")

    @property
    def period(self) -> float:
        """Seconds per step."""
        return 1.0 / self.rate_hz


@dataclass
class LiveStats:
    """Timing of one live episode.

    Attributes:
        target_hz: the control rate asked for.
        ticks: ``perf_counter`` of each step's tick (when its command was read).
        latencies: seconds from each key event's arrival to the step that used it
            reaching the env.
        events: ``(arrival, reached the env)`` ``perf_counter`` times of each key event.
        compute: seconds from each command to its next observation (controller, IODA, env).
        scene_times: seconds each scene took to render.
        scenes: frames whose scene was redrawn (of ``len(ticks) + 1``: the first frame too).
        late: steps whose tick came more than 10% of a period late.
    """

    target_hz: float
    ticks: list[float] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)
    events: list[tuple[float, float]] = field(default_factory=list)
    compute: list[float] = field(default_factory=list)
    scene_times: list[float] = field(default_factory=list)
    scenes: int = 0
    late: int = 0

    @property
    def hz(self) -> float:
        """The achieved control rate over the episode (NaN under 2 steps)."""
        if len(self.ticks) < 2 or self.ticks[-1] <= self.ticks[0]:
            return float("nan")
        return (len(self.ticks) - 1) / (self.ticks[-1] - self.ticks[0])

    def columns(self) -> dict[str, float]:
        """Result columns: ``live_hz``, ``target_hz``, ``latency_ms`` (mean, p95, max), ``step_ms``, ..."""
        lat = np.asarray(self.latencies) * 1e3
        nan = float("nan")
        return {"live_hz": self.hz, "target_hz": self.target_hz,
                "latency_ms": float(lat.mean()) if len(lat) else nan,
                "latency_p95_ms": float(np.percentile(lat, 95)) if len(lat) else nan,
                "latency_max_ms": float(lat.max()) if len(lat) else nan,
                "step_ms": float(np.mean(self.compute) * 1e3) if self.compute else nan,
                "scene_ms": float(np.mean(self.scene_times) * 1e3) if self.scene_times else nan,
                "scene_fraction": self.scenes / (len(self.ticks) + 1),
                "late_steps": self.late}

    def timing(self) -> dict[str, Any]:
        """The raw times (``perf_counter`` seconds): each tick, and each key event's arrival and step."""
        return {"target_hz": self.target_hz, "ticks": self.ticks,
                "key_events": [{"arrival": a, "env": e} for a, e in self.events]}

    def line(self) -> str:
        """One log line."""
        c = self.columns()
        return (f"{len(self.ticks)} steps at {c['live_hz']:.1f} Hz (target {self.target_hz:.0f}); "
                f"key->env latency mean {c['latency_ms']:.1f} ms, p95 {c['latency_p95_ms']:.1f} ms, "
                f"max {c['latency_max_ms']:.1f} ms ({len(self.latencies)} key events); controller+env "
                f"{c['step_ms']:.1f} ms per step; scene ({c['scene_ms']:.0f} ms) redrawn on "
                f"{100 * c['scene_fraction']:.0f}% of steps; {self.late} late steps")


class Painter:
    """Draws frames of one env through a view: the scene (when asked), marks, the panel.

    Args:
        window: the window.
        view: the task's view.
        env: the (unwrapped) task env it renders.
        overlay: ``full`` (condition, OOD and STOP shown) or ``participant`` (hidden).
    """

    def __init__(self, window: Window, view: View, env, overlay: str = "full"):
        if overlay not in ("full", "participant"):
            raise IODAError(f"window.overlay={overlay!r} is unknown; use 'full' or 'participant'")
        self.window, self.view, self.env, self.overlay = window, view, env, overlay
        self._scene = None
        self.scene_seconds = 0.0  # running estimate of a scene's cost
        self.last_scene_seconds = 0.0

    def reset(self) -> None:
        """A new episode: no scene yet."""
        self._scene = None
        self.view.reset()

    def draw(self, obs, info: dict[str, Any], trial: Trial | None, lines: list[str],
             footer: str = "", scene: bool = True, banner: str = "") -> bool:
        """Draw and show one frame; returns whether the scene was redrawn."""
        import pygame

        w = self.window
        redraw = scene or self._scene is None
        if redraw:
            t0 = time.perf_counter()
            frame = self.view.scene(self.env)
            self._scene = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
            cost = self.last_scene_seconds = time.perf_counter() - t0
            self.scene_seconds = cost if not self.scene_seconds else 0.8 * self.scene_seconds + 0.2 * cost
            w.drain()
        w.clear()
        rect = w.blit_scene(self._scene)
        self.view.draw(w, rect, self.env, obs, info, trial)
        y = w.panel_lines(lines + self.view.status(obs, info, trial))
        self.view.panel(w, y, obs, info, trial)
        if footer:
            w.text(footer, (w.panel_rect.left + 16, w.size[1] - 26), "small", DIM)
        if banner:
            w.text(banner, (rect.left + 16, rect.top + 12), "title", ACCENT)
        w.flip()
        w.drain()
        return redraw


class LiveUser(User):
    """The person: ``act`` waits for the control tick and returns the device's command.

    Everything else is the task's own user of the trial (``inner``): its ``reset`` and
    ``observe`` run, and its attributes are read through (nav2d's ``subgoals_reached``,
    the success predicate's ``done``), so a task's bookkeeping and results are the same
    for a person as for a simulated user.

    Args:
        inner: the trial's simulated user (None: no task bookkeeping).
        window: the window.
        painter: draws the frames.
        env: the env as the loop steps it, wrapped in [StampedEnv][ioda.play.live.StampedEnv].
        pacing: the control rate and drawing policy.
        trial: the trial (the view draws its marks).
        label: the screen's name (``episode/<condition>``, ``practice``).
        lines: panel lines above the view's (the condition, under ``overlay=full``).
        max_steps: the step budget, shown as time left.
        may_finish: whether ``return`` ends the episode early (raises [Finish][ioda.play.live.Finish]).
        commands: where the commands come from instead of the device (a replay of D's
            actions); called once per step.
    """

    def __init__(self, inner: User | None, window: Window, painter: Painter, env: StampedEnv,
                 pacing: Pacing, trial: Trial | None = None, label: str = "episode",
                 lines: list[str] | None = None, max_steps: int | None = None,
                 may_finish: bool = False, commands: Callable[[], np.ndarray] | None = None):
        self.inner, self.window, self.painter, self.env = inner, window, painter, env
        self.pacing, self.trial, self.label = pacing, trial, label
        self.lines, self.max_steps, self.may_finish = list(lines or []), max_steps, may_finish
        self.commands = commands
        self.restarts = 0
        self.reset_state()

    def __getattr__(self, name: str):
        inner = self.__dict__.get("inner")
        if inner is None or name.startswith("__"):
            raise AttributeError(name)
        return getattr(inner, name)

    def reset_state(self) -> None:
        """Forget the attempt: timing, frames, the pending key events."""
        self.stats = LiveStats(self.pacing.rate_hz)
        self.frames: list[np.ndarray] = []
        self.steps = 0
        self.paused = False
        self._deadline: float | None = None
        self._pending: list[float] = []
        self._since_scene = 0
        self._drawn = False
        self._flags: dict[str, Any] = {}
        self._log_start = len(self.window.key_log)
        self.painter.reset()

    @property
    def key_log(self) -> list[dict[str, Any]]:
        """The key events of this attempt (a replayable key log)."""
        return self.window.key_log[self._log_start:]

    def reset(self) -> None:
        if self.inner is not None:
            self.inner.reset()
        self.reset_state()
        self.window.start(self.label)

    def act(self, obs, info: dict[str, Any]) -> np.ndarray:
        if not self._drawn:
            self._draw(obs, info, scene=True)
        period = self.pacing.period
        if self._deadline is None:
            self._deadline = time.perf_counter() + period
        while True:
            frame = self.window.tick(self._deadline if self.pacing.realtime else None)
            requests = frame.requests()
            if "quit" in requests:
                raise Quit
            if "restart" in requests:
                self.restarts += 1
                raise Restart
            if "finish" in requests and self.may_finish:
                raise Finish
            if requests.count("pause") % 2:
                self.paused = not self.paused
            now = time.perf_counter()
            if not self.paused:
                break
            self._draw(obs, info, scene=False, banner="paused: space to go on")
            self._deadline = now + period
        if self.pacing.realtime and now > self._deadline + 0.1 * period:
            self.stats.late += 1
        self.stats.ticks.append(now)
        self._pending = frame.key_times
        # Late steps catch up on the schedule, so simulated time keeps to the wall clock;
        # more than CATCH_UP behind, the schedule starts again from now (counted as late).
        self._deadline = self._deadline + period if self.pacing.realtime else now
        if self._deadline < now - CATCH_UP:
            self._deadline = now + period
        self._acted = now
        return self.window.device.command() if self.commands is None else self.commands()

    def observe(self, obs, info: dict[str, Any]) -> None:
        now = time.perf_counter()
        self.window.drain()
        if self.inner is not None:
            self.inner.observe(obs, info)
        self.stats.compute.append(now - self._acted)
        self.stats.latencies.extend(self.env.stepped_at - t for t in self._pending)
        self.stats.events.extend((t, self.env.stepped_at) for t in self._pending)
        self._pending = []
        self.steps += 1
        step = info.get("ioda", {})
        self._flags = {"ood": step.get("ood", False), "stopped": step.get("stopped", False),
                       "index": step.get("index", -1)}
        if self.pacing.realtime:
            slack = self._deadline - now
            scene = slack > 1.1 * self.painter.scene_seconds or self._since_scene + 1 >= self.pacing.max_skip
        else:
            scene = self.steps % self.pacing.scene_every == 0
        self._draw(obs, info, scene=scene)

    def _draw(self, obs, info: dict[str, Any], scene: bool, banner: str = "") -> None:
        lines = list(self.lines)
        if self.max_steps:
            total = self.max_steps * self.pacing.period
            digits = 0 if total >= 10 else 1
            lines.append(f"time {self.steps * self.pacing.period:.1f} / {total:.{digits}f} s")
        if self.painter.overlay == "full":
            if self._flags.get("ood"):
                lines.append(f"!OOD: the policy sees row {self._flags['index']} of D")
            if self._flags.get("stopped"):
                lines.append("!STOP: the robot's axes are held")
        latency = f"{self.stats.latencies[-1] * 1e3:.0f} ms" if self.stats.latencies else "-"
        paced = "" if self.pacing.realtime else " (unpaced)"
        footer = f"frame {self.window.frame}  {self.stats.hz:4.1f} Hz{paced}  key->env {latency}"
        redrawn = self.painter.draw(obs, info, self.trial, lines, footer, scene, banner)
        self.stats.scenes += int(redrawn)
        if redrawn:
            self.stats.scene_times.append(self.painter.last_scene_seconds)
        self._since_scene = 0 if redrawn else self._since_scene + 1
        self._drawn = True
        every = self.pacing.video_every
        if every and self.steps % every == 0 and not banner:
            self.frames.append(self.window.capture(self.pacing.video_scale))


def drive(env, live: LiveUser, max_steps: int, trial: Trial, expectation=None) -> Episode:
    """Run one live episode with [ioda.run_episode][]; a restart runs the trial again."""
    while True:
        try:
            return trial.run(env, max_steps, expectation, user=live)
        except Restart:
            log.info("%s: restarted by the person (%d so far)", live.label, live.restarts)
