"""Measure key-to-env latency end to end: real key presses injected into the X server.

    xvfb-run -a python -m ioda.play.latency task=pour condition=ioda
    python -m ioda.play.latency task=nav2d presses=60          (on a desktop: hands off)

It runs one ``ioda-play`` episode in real time while a thread presses and releases the
right arrow key through the X server's XTEST extension (as a keyboard would) at random
moments, noting when; the episode's ``timing_0.json`` says when each key event arrived in the window and
when its step reached the env. Printed per event: press -> arrival (the window's event
loop), arrival -> env (waiting for the tick, the controller with IODA, the env), and the
achieved control rate. Needs an X display (libX11, libXtst); the overrides are ioda-play's.
Without a window manager (Xvfb) the window has the keyboard while the pointer is over it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import random
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ioda.core.errors import IODAError


class FakeKeyboard:
    """Key events through the X server's XTEST extension (libXtst), as a keyboard makes them."""

    def __init__(self):
        try:
            self.x11 = ctypes.cdll.LoadLibrary(ctypes.util.find_library("X11") or "libX11.so.6")
            self.xtst = ctypes.cdll.LoadLibrary(ctypes.util.find_library("Xtst") or "libXtst.so.6")
        except OSError as exc:
            raise IODAError(f"ioda.play.latency needs libX11 and libXtst (an X display): {exc}") from exc
        self.x11.XOpenDisplay.restype = ctypes.c_void_p
        self.x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        self.x11.XStringToKeysym.restype = ctypes.c_ulong
        self.x11.XStringToKeysym.argtypes = [ctypes.c_char_p]
        self.x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        self.x11.XFlush.argtypes = [ctypes.c_void_p]
        self.x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        self.xtst.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        self.display = self.x11.XOpenDisplay(None)
        if not self.display:
            raise IODAError("ioda.play.latency cannot open the X display (is DISPLAY set? try xvfb-run -a)")

    def key(self, name: str, down: bool) -> float:
        """Press or release ``name`` (an X keysym: ``Right``); the ``perf_counter`` it was sent at."""
        code = self.x11.XKeysymToKeycode(self.display, self.x11.XStringToKeysym(name.encode()))
        self.xtst.XTestFakeKeyEvent(self.display, code, int(down), 0)
        sent = time.perf_counter()
        self.x11.XFlush(self.display)
        return sent

    def close(self) -> None:
        """Close the connection."""
        self.x11.XCloseDisplay(self.display)


def press_keys(presses: int, gap: tuple[float, float], stop: threading.Event, times: list[float]) -> None:
    """Once the window is up, press and release ``right`` ``presses`` times at random moments."""
    import pygame

    while not stop.is_set() and not (pygame.display.get_init() and pygame.display.get_surface()):
        time.sleep(0.05)
    time.sleep(1.0)  # the first frames
    keyboard, rng = FakeKeyboard(), random.Random(0)
    try:
        for i in range(2 * presses):
            if stop.is_set():
                return
            time.sleep(rng.uniform(*gap))
            times.append(keyboard.key("Right", down=i % 2 == 0))
    finally:
        keyboard.close()


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point: ``key=value`` ioda-play overrides, plus ``presses=N``."""
    from ioda.bench.compose import compose
    from ioda.play.app import play

    args = list(sys.argv[1:] if argv is None else argv)
    presses = next((int(a.split("=", 1)[1]) for a in args if a.startswith("presses=")), 40)
    overrides = [a for a in args if not a.startswith("presses=")]
    cfg = compose("play", ["device=keyboard", "participant=latency", "window.video=false", *overrides])
    out = Path(tempfile.mkdtemp(prefix="ioda-latency-"))
    stop, pressed = threading.Event(), []
    period = 1.0 / 20
    injector = threading.Thread(target=press_keys, args=(presses, (2 * period, 6 * period), stop, pressed),
                                daemon=True)
    injector.start()
    try:
        play(cfg, out)
    finally:
        stop.set()
        injector.join(timeout=5)
    timing = json.loads((out / "timing_0.json").read_text())
    events = timing["key_events"]
    ticks = np.asarray(timing["ticks"])
    n = min(len(pressed), len(events))
    if n == 0:
        raise IODAError(f"no key event reached the window ({len(pressed)} pressed): is it focused?")
    press = np.asarray(pressed[:n])
    arrival = np.array([e["arrival"] for e in events[:n]])
    env = np.array([e["env"] for e in events[:n]])
    rate = (len(ticks) - 1) / (ticks[-1] - ticks[0])

    def row(name: str, seconds: np.ndarray) -> str:
        ms = seconds * 1e3
        return (f"| {name} | {ms.mean():.1f} | {np.median(ms):.1f} | {np.percentile(ms, 95):.1f} | "
                f"{ms.max():.1f} |")

    print(f"{cfg.task.name}/{cfg.condition.name}: {len(ticks)} steps at {rate:.2f} Hz (target "
          f"{timing['target_hz']:.0f}); {n} of {len(pressed)} injected key events matched\n")
    print("| latency (ms) | mean | median | p95 | max |\n| --- | --- | --- | --- | --- |")
    print(row("press -> window", arrival - press))
    print(row("window -> env", env - arrival))
    print(row("press -> env", env - press))
    print(f"\njob folder: {out}")


if __name__ == "__main__":
    main()
