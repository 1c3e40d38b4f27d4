"""Input devices: where a person's command on the user's axes comes from.

A device sees every pygame event the window receives ([handle][ioda.play.devices.Device.handle])
and is read once per control step ([command][ioda.play.devices.Device.command]). Commands
are in ``[-1, 1]`` per axis, the scale the simulated users command in: a full key press or
a full stick is the task's full rate (nav2d: 0.05 plane units per step; pour: 1.5 rad/s).

* [KeyboardDevice][ioda.play.devices.KeyboardDevice]: one key pair per axis (arrow keys
  first); a held ``left shift`` scales the command to ``slow`` (fine control).
* [GamepadDevice][ioda.play.devices.GamepadDevice]: one stick axis per user axis, with a
  dead zone; buttons may pause, restart or finish.
* [ScriptedDevice][ioda.play.devices.ScriptedDevice]: a keyboard that replays a key log
  by posting real key events into pygame's queue, so tests drive the window itself.

The window's own keys work with every device: ``space`` pauses, ``r`` restarts the
episode, ``return`` continues (and ends practice early), ``escape`` quits.
"""

from __future__ import annotations

import fnmatch
import json
import random
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pygame

from ioda.core.errors import IODAError
from ioda.core.validation import check_int

KEY_PAIRS: tuple[tuple[str, str], ...] = (
    ("left", "right"), ("down", "up"), ("a", "d"), ("s", "w"), ("j", "l"), ("k", "i"))
"""Default (negative, positive) key of each driven axis, in order; ``r`` is left for restart."""
CONTROL_KEYS: dict[str, str] = {"space": "pause", "r": "restart", "return": "finish",
                                "enter": "finish", "escape": "quit"}
"""The window's keys (key name -> request); no device may use them for an axis."""
REQUESTS = ("pause", "restart", "finish", "quit")


def key_code(name: str) -> int:
    """The pygame key code of a key name (``"right"``, ``"left shift"``, ``"a"``)."""
    try:
        return pygame.key.key_code(str(name))
    except ValueError:
        raise IODAError(f"unknown key name {name!r}; use pygame's names such as 'left', 'right', "
                        "'up', 'down', 'a', 'left shift', 'space' (see pygame.key.name)") from None


class Device:
    """An input device: the command on ``n_axes`` user axes, from the events it sees."""

    n_axes: int = 0

    def bind(self, n_axes: int) -> None:
        """Drive ``n_axes`` axes from now on (called when the window opens a driven screen)."""
        self.n_axes = check_int("n_axes", n_axes, low=1)

    def start(self, screen: str) -> None:
        """A new screen named ``screen`` starts: forget held inputs."""

    def handle(self, event) -> str | None:
        """See one pygame event; returns a request (``pause``, ``restart``, ``finish``, ``quit``) or None."""
        return None

    def command(self) -> np.ndarray:
        """The command ``(n_axes,)`` in ``[-1, 1]`` now."""
        raise NotImplementedError

    def due(self, screen: str, frame: int, fraction: float) -> list:
        """Events to post now, ``fraction`` of the way through ``frame`` of ``screen`` (scripts only)."""
        return []

    def next_due(self, screen: str, frame: int) -> float | None:
        """The fraction of ``frame`` at which the next scripted event is due, or None."""
        return None


class KeyboardDevice(Device):
    """Key pairs drive the axes: the positive key gives ``+speed``, the negative ``-speed``.

    Held keys are tracked from key events (not from the keyboard's state), so posted
    events drive it exactly like real ones.

    Args:
        keys: ``[negative, positive]`` key names per axis, in the order of the driven
            axes (the user's axes first); None = [KEY_PAIRS][ioda.play.devices.KEY_PAIRS].
        speed: the command of a full press, in ``(0, 1]`` (1 = the task's full rate).
        slow_key: the key that scales the command to ``slow`` while held (None: none).
        slow: the fraction of ``speed`` while ``slow_key`` is held.
    """

    def __init__(self, keys: Sequence[Sequence[str]] | None = None, speed: float = 1.0,
                 slow_key: str | None = "left shift", slow: float = 0.2):
        if not 0 < speed <= 1:
            raise IODAError(f"speed={speed!r} must be in (0, 1]: 1 is the task's full rate")
        if not 0 < slow <= 1:
            raise IODAError(f"slow={slow!r} must be in (0, 1], a fraction of speed")
        self.keys = None if keys is None else [list(pair) for pair in keys]
        self.speed, self.slow_key, self.slow = float(speed), slow_key, float(slow)
        self.held: set[int] = set()

    def bind(self, n_axes: int) -> None:
        super().bind(n_axes)
        pairs = KEY_PAIRS if self.keys is None else self.keys
        if len(pairs) < n_axes or any(len(p) != 2 for p in pairs):
            raise IODAError(f"device.keys must give a [negative, positive] key pair for each of the "
                            f"{n_axes} driven axes, got {pairs!r}")
        self._codes = [(key_code(neg), key_code(pos)) for neg, pos in pairs[:n_axes]]
        control = {key_code(k) for k in CONTROL_KEYS}
        clash = [name for pair in pairs[:n_axes] for name in pair if key_code(name) in control]
        if clash:
            raise IODAError(f"device.keys uses {clash}, which the window keeps for "
                            f"{', '.join(f'{k}={v}' for k, v in CONTROL_KEYS.items())}")
        self._slow = None if self.slow_key is None else key_code(self.slow_key)

    def start(self, screen: str) -> None:
        self.held.clear()  # a key held across screens must not move the next episode's robot

    def handle(self, event) -> str | None:
        if event.type == pygame.KEYDOWN:
            self.held.add(event.key)
        elif event.type == pygame.KEYUP:
            self.held.discard(event.key)
        elif event.type == pygame.WINDOWFOCUSLOST:
            self.held.clear()  # the key-up events go to another window
        return None

    def command(self) -> np.ndarray:
        scale = self.speed * (self.slow if self._slow in self.held else 1.0)
        return np.array([scale * ((pos in self.held) - (neg in self.held)) for neg, pos in self._codes],
                        dtype=np.float64)


class GamepadDevice(Device):
    """Stick axes drive the user's axes, with a dead zone; buttons may send requests.

    A stick value ``v`` becomes ``sign(v) * (|v| - dead_zone) / (1 - dead_zone)`` outside the
    dead zone and 0 inside it, times ``speed``.

    Args:
        index: which joystick pygame opens (0 = the first).
        axes: the stick axis of each driven axis; None = ``0, 1, ...``.
        invert: per driven axis, whether to flip its sign (a stick's y grows downward).
        dead_zone: stick travel in ``[0, 1)`` that counts as zero.
        speed: the command of a full stick, in ``(0, 1]``.
        buttons: request -> button number (``pause``, ``restart``, ``finish``, ``quit``).
        joystick: an opened joystick (anything with ``get_axis``); None opens ``index``.
    """

    def __init__(self, index: int = 0, axes: Sequence[int] | None = None,
                 invert: Sequence[bool] | None = None, dead_zone: float = 0.15, speed: float = 1.0,
                 buttons: dict[str, int] | None = None, joystick: Any = None):
        if not 0 <= dead_zone < 1:
            raise IODAError(f"dead_zone={dead_zone!r} must be in [0, 1)")
        if not 0 < speed <= 1:
            raise IODAError(f"speed={speed!r} must be in (0, 1]")
        buttons = {"pause": 7, "restart": 6, "finish": 0} if buttons is None else dict(buttons)
        unknown = sorted(set(buttons) - set(REQUESTS))
        if unknown:
            raise IODAError(f"device.buttons has unknown requests {unknown}; accepted: {', '.join(REQUESTS)}")
        self.index, self.axes, self.invert = index, axes, invert
        self.dead_zone, self.speed = float(dead_zone), float(speed)
        self.buttons = {int(b): r for r, b in buttons.items()}
        self.joystick = joystick

    def bind(self, n_axes: int) -> None:
        super().bind(n_axes)
        if self.joystick is None:
            pygame.joystick.init()
            if pygame.joystick.get_count() <= self.index:
                raise IODAError(f"no gamepad {self.index}: pygame sees {pygame.joystick.get_count()} "
                                "joystick(s); plug one in, or use device=keyboard")
            self.joystick = pygame.joystick.Joystick(self.index)
        axes = list(range(n_axes)) if self.axes is None else list(self.axes)
        invert = [False] * n_axes if self.invert is None else [bool(v) for v in self.invert]
        if len(axes) < n_axes or len(invert) < n_axes:
            raise IODAError(f"device.axes and device.invert need one entry per driven axis "
                            f"({n_axes}), got axes={axes}, invert={invert}")
        self._axes, self._signs = axes[:n_axes], [-1.0 if i else 1.0 for i in invert[:n_axes]]

    def handle(self, event) -> str | None:
        if event.type == pygame.JOYBUTTONDOWN:
            return self.buttons.get(event.button)
        return None

    def command(self) -> np.ndarray:
        values = np.array([self.joystick.get_axis(a) for a in self._axes], dtype=np.float64)
        return self.speed * np.asarray(self._signs) * dead_zone(values, self.dead_zone)


def dead_zone(values, zone: float) -> np.ndarray:
    """Stick values with ``|v| <= zone`` set to 0 and the rest rescaled to reach 1 at full travel.

    Example:
        >>> dead_zone([0.1, 0.575, -1.0], 0.15).round(3).tolist()
        [0.0, 0.5, -1.0]
    """
    v = np.clip(np.asarray(values, dtype=np.float64), -1.0, 1.0)
    return np.where(np.abs(v) <= zone, 0.0, np.sign(v) * (np.abs(v) - zone) / (1 - zone))


@dataclass(frozen=True)
class ScriptedKey:
    """One entry of a key log: press (``down``) or release a key at ``frame`` of a screen.

    Attributes:
        screen: a glob over screen names (``episode/*``, ``questions/ioda/*``); ``*`` = any.
        frame: the frame of that screen (an episode's frame ``k`` feeds its step ``k``).
        key: the key name.
        down: True for a press, False for a release.
        at: when within the frame, as a fraction in ``[0, 1)`` (real-time runs only).
        once: post it on the first matching screen only (by default every matching screen
            gets it: each question screen, a restarted episode).
    """

    screen: str
    frame: int
    key: str
    down: bool
    at: float = 0.0
    once: bool = False


def load_key_log(log: str | Path | Sequence[dict]) -> list[ScriptedKey]:
    """A key log from a JSON/YAML file or a list of ``{screen, frame, down|up, at, once}`` entries.

    This is the format ``ioda-play`` records into each job's ``keys_<episode>.json``.
    """
    if isinstance(log, str | Path):
        path = Path(log)
        if not path.is_file():
            raise IODAError(f"no key log at {str(path)!r}")
        if path.suffix in (".yaml", ".yml"):
            from omegaconf import OmegaConf

            log = OmegaConf.to_container(OmegaConf.load(path))
        else:
            log = json.loads(path.read_text())
    if not isinstance(log, Sequence) or isinstance(log, str):
        raise IODAError(f"a key log is a list of entries, got {type(log).__name__}")
    entries = []
    for i, entry in enumerate(log):
        entry = dict(entry)
        if ("down" in entry) == ("up" in entry):
            raise IODAError(f"key log entry {i} {entry} needs exactly one of 'down' or 'up' (a key name)")
        frame = check_int(f"key log entry {i} {entry}: frame", entry.get("frame"), low=0)
        at = float(entry.get("at", 0.0))
        if not 0 <= at < 1:
            raise IODAError(f"key log entry {i} {entry}: at must be in [0, 1)")
        unknown = sorted(set(entry) - {"screen", "frame", "down", "up", "at", "once"})
        if unknown:
            raise IODAError(f"key log entry {i} has unknown keys {unknown}; accepted: screen, frame, "
                            "down, up, at, once")
        down = "down" in entry
        entries.append(ScriptedKey(str(entry.get("screen", "*")), frame,
                                   str(entry["down" if down else "up"]), down, at,
                                   bool(entry.get("once", False))))
    return entries


def key_log_for(commands, keys: tuple[str, str] = ("left", "right"),
                screen: str = "episode/*") -> list[dict[str, Any]]:
    """The key log that holds ``keys`` as a one-axis ``commands`` sequence (-1, 0, +1 per step) asks.

    It turns a simulated user's (rounded) commands into a script that a
    [ScriptedDevice][ioda.play.devices.ScriptedDevice] plays through the window.

    Example:
        >>> key_log_for([1, 1, 0, -1])  # doctest: +NORMALIZE_WHITESPACE
        [{'screen': 'episode/*', 'frame': 0, 'down': 'right'},
         {'screen': 'episode/*', 'frame': 2, 'up': 'right'},
         {'screen': 'episode/*', 'frame': 3, 'down': 'left'}]
    """
    names = {-1.0: keys[0], 1.0: keys[1]}
    log, held = [], 0.0
    for frame, command in enumerate(np.asarray(commands, dtype=np.float64).reshape(-1)):
        if command not in (-1.0, 0.0, 1.0):
            raise IODAError(f"step {frame}: a key holds -1, 0 or +1, got {command}; round the commands")
        if command != held:
            if held:
                log.append({"screen": screen, "frame": frame, "up": names[held]})
            if command:
                log.append({"screen": screen, "frame": frame, "down": names[command]})
            held = command
    return log


class ScriptedDevice(KeyboardDevice):
    """A keyboard whose key events come from a key log, posted into pygame's event queue.

    Every event goes through the window's event loop like a real key (pause, restart and
    the questionnaire's keys included), so a test drives the real window.

    Args:
        log: the key log (a file or a list, see [load_key_log][ioda.play.devices.load_key_log]).
        jitter: in real-time runs, post each event at a random moment of its frame instead
            of its ``at`` (to measure latency as a person's presses would see it).
        seed: seed of the jitter.
        keys: as for [KeyboardDevice][ioda.play.devices.KeyboardDevice].
        speed: as for [KeyboardDevice][ioda.play.devices.KeyboardDevice].
        slow_key: as for [KeyboardDevice][ioda.play.devices.KeyboardDevice].
        slow: as for [KeyboardDevice][ioda.play.devices.KeyboardDevice].
    """

    def __init__(self, log: str | Path | Sequence[dict] = (), jitter: bool = False, seed: int = 0,
                 keys: Sequence[Sequence[str]] | None = None, speed: float = 1.0,
                 slow_key: str | None = "left shift", slow: float = 0.2):
        super().__init__(keys, speed, slow_key, slow)
        self.log = load_key_log(log)
        self.jitter, self._rng = bool(jitter), random.Random(seed)
        self._checked = False
        self._mine: list[int] = []  # entries of the current screen
        self._posted: set[int] = set()
        self._spent: set[int] = set()  # `once` entries already posted
        self._at: dict[int, float] = {}

    def bind(self, n_axes: int) -> None:
        super().bind(n_axes)
        if not self._checked:  # a misspelt key fails when the window opens, not mid-study
            for entry in self.log:
                key_code(entry.key)
            self._checked = True

    def start(self, screen: str) -> None:
        super().start(screen)
        self._posted = set()
        self._mine = [i for i, e in enumerate(self.log)
                      if fnmatch.fnmatchcase(screen, e.screen) and i not in self._spent]
        self._at = {i: (self._rng.random() if self.jitter else self.log[i].at) for i in self._mine}

    def due(self, screen: str, frame: int, fraction: float) -> list:
        out = []
        for i in self._mine:
            entry = self.log[i]
            if i not in self._posted and entry.frame == frame and self._at[i] <= fraction:
                self._posted.add(i)
                if entry.once:
                    self._spent.add(i)
                kind = pygame.KEYDOWN if entry.down else pygame.KEYUP
                out.append(pygame.event.Event(kind, key=key_code(entry.key), mod=0, scripted=True))
        return out

    def next_due(self, screen: str, frame: int) -> float | None:
        pending = [self._at[i] for i in self._mine if i not in self._posted and self.log[i].frame == frame]
        return min(pending) if pending else None
