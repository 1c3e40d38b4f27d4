"""The pygame window: screens counted in frames, events with their arrival times, drawing.

A screen is one named stretch of the session (``message/welcome``, ``practice``,
``replay/0``, ``episode/ioda``, ``questions/ioda/surprise``); its frames count from 0.
[tick][ioda.play.window.Window.tick] is one frame: it posts the device's scripted events
due in it, waits until the frame's deadline while taking every event as it arrives (so
its arrival time is the time of the press, not of the next frame), and turns the
window's keys into requests. Every key event is logged as ``{screen, frame, down|up}``:
the key log a [ScriptedDevice][ioda.play.devices.ScriptedDevice] replays.

Headless: ``SDL_VIDEODRIVER=dummy`` (no display at all) or Xvfb; the drawn surface is the
same, and [save_png][ioda.play.window.Window.save_png] writes it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pygame

from ioda.core.errors import IODAError
from ioda.core.files import atomic_path
from ioda.play.devices import CONTROL_KEYS, Device

BACKGROUND = (24, 26, 30)
PANEL = (38, 41, 48)
TEXT = (230, 232, 236)
DIM = (150, 155, 165)
ACCENT = (250, 200, 60)
ALERT = (235, 90, 80)


@dataclass
class Input:
    """One thing that happened in a frame.

    Attributes:
        kind: ``request`` (``pause``, ``restart``, ``finish``, ``quit``), ``key`` (a key
            press: ``value`` is the key name) or ``click`` (``value`` is the position).
        value: what, as above.
        t: ``time.perf_counter()`` when the event was taken from the queue.
    """

    kind: str
    value: Any
    t: float


@dataclass
class Frame:
    """What [tick][ioda.play.window.Window.tick] saw: its inputs, and the key events with times."""

    inputs: list[Input] = field(default_factory=list)
    key_times: list[float] = field(default_factory=list)

    def requests(self) -> list[str]:
        """The requests of the frame, in order."""
        return [i.value for i in self.inputs if i.kind == "request"]


class Window:
    """A pygame window with a scene area on the left and a text panel on the right.

    Args:
        device: the input device; it sees every event.
        size: window size ``(width, height)`` in pixels.
        panel: width of the right-hand panel (pixels).
        title: the window's title.
        font_size: base text size (pixels).
    """

    def __init__(self, device: Device, size: tuple[int, int] = (960, 600), panel: int = 300,
                 title: str = "ioda-play", font_size: int = 20):
        width, height = (int(v) for v in size)
        if width < panel + 200 or height < 300:
            raise IODAError(f"window.size={list(size)} is too small: at least [{panel + 200}, 300]")
        self.device, self.size, self.panel_width = device, (width, height), int(panel)
        pygame.display.init()
        pygame.font.init()
        pygame.display.set_caption(title)
        self.surface = pygame.display.set_mode(self.size)
        self.driver = pygame.display.get_driver()
        self.fonts = {k: pygame.font.Font(None, round(font_size * s))
                      for k, s in (("small", 0.85), ("text", 1.0), ("large", 1.5), ("title", 2.0))}
        self.label, self.frame = "", 0
        self.key_log: list[dict[str, Any]] = []
        self._early: list[tuple[Any, float]] = []  # taken by drain(), handled by the next tick
        self._control = {pygame.key.key_code(k): r for k, r in CONTROL_KEYS.items()}

    # -- screens and frames ---------------------------------------------------------------

    @property
    def scene_rect(self) -> pygame.Rect:
        """Where the task's scene is drawn."""
        return pygame.Rect(0, 0, self.size[0] - self.panel_width, self.size[1])

    @property
    def panel_rect(self) -> pygame.Rect:
        """Where the panel's text is drawn."""
        return pygame.Rect(self.size[0] - self.panel_width, 0, self.panel_width, self.size[1])

    def start(self, label: str, n_axes: int | None = None) -> None:
        """Start the screen ``label``: frames count from 0; the device drives ``n_axes`` axes."""
        if n_axes is not None:
            self.device.bind(n_axes)
        self.label, self.frame = label, 0
        self.device.start(label)
        self._early.clear()
        pygame.event.clear()  # nothing pressed before the screen belongs to it

    def drain(self) -> None:
        """Take the events waiting now, noting their arrival; the next tick handles them.

        The loop calls it between its slow parts (the env's step, the scene), so that a key
        pressed meanwhile is timed when it was pressed, not when the next tick looks.
        """
        now = time.perf_counter()
        self._early.extend((event, now) for event in pygame.event.get())

    def tick(self, deadline: float | None) -> Frame:
        """One frame: post due scripted events, take events until ``deadline`` (None: no wait)."""
        start = time.perf_counter()
        seen = Frame()
        for event, t in self._early:
            self._take(event, t, seen)
        self._early.clear()
        while True:
            now = time.perf_counter()
            span = None if deadline is None else max(deadline - start, 1e-9)
            fraction = 0.0 if span is None else min((now - start) / span, 1.0)
            for event in self.device.due(self.label, self.frame, fraction):
                pygame.event.post(event)
            for event in pygame.event.get():
                self._take(event, time.perf_counter(), seen)
            now = time.perf_counter()
            if deadline is None or now >= deadline:
                break
            wake = deadline
            due = self.device.next_due(self.label, self.frame)
            if due is not None:
                wake = min(wake, start + due * span)
            event = pygame.event.wait(max(1, int((wake - now) * 1000)))
            if event.type != pygame.NOEVENT:
                self._take(event, time.perf_counter(), seen)
        self.frame += 1
        return seen

    def _take(self, event, t: float, seen: Frame) -> None:
        if event.type == pygame.QUIT:
            seen.inputs.append(Input("request", "quit", t))
            return
        request = self.device.handle(event)
        if request is not None:
            seen.inputs.append(Input("request", request, t))
        if event.type in (pygame.KEYDOWN, pygame.KEYUP):
            down = event.type == pygame.KEYDOWN
            name = pygame.key.name(event.key)
            self.key_log.append({"screen": self.label, "frame": self.frame,
                                 "down" if down else "up": name})
            seen.key_times.append(t)
            if down:
                seen.inputs.append(Input("key", name, t))
                if event.key in self._control:
                    seen.inputs.append(Input("request", self._control[event.key], t))
        elif event.type == pygame.MOUSEBUTTONDOWN:
            seen.inputs.append(Input("click", tuple(event.pos), t))

    # -- drawing ---------------------------------------------------------------------------

    def clear(self) -> None:
        """Fill the window with the background and the panel."""
        self.surface.fill(BACKGROUND)
        pygame.draw.rect(self.surface, PANEL, self.panel_rect)

    def blit_scene(self, scene: pygame.Surface | np.ndarray) -> pygame.Rect:
        """Draw an RGB array (or surface) into the scene area, fitted and centred; its rect."""
        if isinstance(scene, np.ndarray):
            scene = pygame.surfarray.make_surface(np.ascontiguousarray(scene.swapaxes(0, 1)))
        area = self.scene_rect
        scale = min(area.width / scene.get_width(), area.height / scene.get_height())
        size = (round(scene.get_width() * scale), round(scene.get_height() * scale))
        rect = pygame.Rect((0, 0), size)
        rect.center = area.center
        self.surface.blit(pygame.transform.smoothscale(scene, size), rect)
        return rect

    def text(self, line: str, pos: tuple[int, int], font: str = "text",
             color: tuple[int, int, int] = TEXT) -> int:
        """Draw one line of text at ``pos`` (top left); returns the y below it."""
        image = self.fonts[font].render(line, True, color)
        self.surface.blit(image, pos)
        return pos[1] + image.get_height() + 4

    def wrapped(self, text: str, rect: pygame.Rect, font: str = "text",
                color: tuple[int, int, int] = TEXT, y: int | None = None) -> int:
        """Draw ``text`` word-wrapped into ``rect`` from ``y``; blank lines are kept; the y below."""
        y = rect.top if y is None else y
        for paragraph in str(text).split("\n"):
            line = ""
            for word in paragraph.split():
                trial = f"{line} {word}".strip()
                if self.fonts[font].size(trial)[0] > rect.width and line:
                    y = self.text(line, (rect.left, y), font, color)
                    line = word
                else:
                    line = trial
            y = self.text(line, (rect.left, y), font, color)
        return y

    def panel_lines(self, lines: list[str], y: int = 16, font: str = "text") -> int:
        """Draw ``lines`` down the panel from ``y``; a line starting with ``!`` is an alert."""
        left = self.panel_rect.left + 16
        for line in lines:
            color = ALERT if line.startswith("!") else TEXT
            y = self.text(line.lstrip("!"), (left, y), font, color)
        return y

    def flip(self) -> None:
        """Show what was drawn."""
        pygame.display.flip()

    def capture(self, scale: float = 1.0) -> np.ndarray:
        """The window's pixels as an ``(h, w, 3)`` uint8 array, scaled by ``scale``."""
        surface = self.surface
        if scale != 1.0:
            size = (max(1, round(self.size[0] * scale)), max(1, round(self.size[1] * scale)))
            surface = pygame.transform.smoothscale(surface, size)
        return pygame.surfarray.array3d(surface).swapaxes(0, 1).copy()

    def save_png(self, path: str | Path) -> Path:
        """Write the window's pixels to a PNG file (whole or not at all)."""
        path = Path(path)
        with atomic_path(path) as tmp:
            pygame.image.save(self.surface, str(tmp), "png")
        return path

    def close(self) -> None:
        """Close the window."""
        pygame.display.quit()
