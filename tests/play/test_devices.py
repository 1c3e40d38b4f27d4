"""Devices turn the window's events into commands; a scripted device replays a key log through it."""

import numpy as np
import pygame
import pytest

from ioda.core.errors import IODAError
from ioda.play.devices import GamepadDevice, KeyboardDevice, ScriptedDevice, dead_zone, load_key_log
from ioda.play.window import Window


@pytest.fixture
def window_of():
    opened = []

    def make(device, n_axes=2):
        window = Window(device)
        window.start("episode/test", n_axes)
        opened.append(window)
        return window

    yield make
    for window in opened:
        window.close()


def _key(kind, name):
    return pygame.event.Event(kind, key=pygame.key.key_code(name), mod=0)


def test_held_arrow_keys_drive_the_axes_and_shift_slows_them(window_of):
    device = KeyboardDevice(slow=0.25)
    window = window_of(device)
    pygame.event.post(_key(pygame.KEYDOWN, "right"))
    pygame.event.post(_key(pygame.KEYDOWN, "down"))
    window.tick(None)
    assert device.command().tolist() == [1.0, -1.0]
    pygame.event.post(_key(pygame.KEYDOWN, "left shift"))
    window.tick(None)
    assert device.command().tolist() == [0.25, -0.25]
    pygame.event.post(_key(pygame.KEYUP, "right"))
    pygame.event.post(_key(pygame.KEYUP, "left shift"))
    window.tick(None)
    assert device.command().tolist() == [0.0, -1.0]


def test_a_new_screen_forgets_held_keys(window_of):
    device = KeyboardDevice()
    window = window_of(device, 1)
    pygame.event.post(_key(pygame.KEYDOWN, "right"))
    window.tick(None)
    window.start("episode/next")
    assert device.command().tolist() == [0.0]


def test_window_keys_become_requests_and_the_key_log_records_events(window_of):
    window = window_of(KeyboardDevice(), 1)
    for name in ("space", "r", "escape"):
        pygame.event.post(_key(pygame.KEYDOWN, name))
    frame = window.tick(None)
    assert frame.requests() == ["pause", "restart", "quit"]
    expected = [{"screen": "episode/test", "frame": 0, "down": n} for n in ("space", "r", "escape")]
    assert window.key_log == expected


def test_an_axis_key_that_the_window_keeps_is_refused():
    with pytest.raises(IODAError, match="'r'"):
        Window(KeyboardDevice(keys=[["left", "r"]])).start("episode/x", 1)


def test_too_few_key_pairs_and_unknown_key_names_are_refused():
    window = Window(KeyboardDevice(keys=[["left", "right"]]))
    with pytest.raises(IODAError, match="each of the 2 driven axes"):
        window.start("episode/x", 2)
    with pytest.raises(IODAError, match="unknown key name 'nokey'"):
        KeyboardDevice(keys=[["left", "nokey"]]).bind(1)


def test_dead_zone_zeroes_small_values_and_rescales_the_rest():
    assert dead_zone([0.1, -0.15, 0.575, -1.0, 2.0], 0.15).round(6).tolist() == [0.0, 0.0, 0.5, -1.0, 1.0]


class FakeStick:
    def __init__(self, values):
        self.values = values

    def get_axis(self, i):
        return self.values[i]


def test_gamepad_maps_stick_axes_with_dead_zone_inversion_and_buttons(window_of):
    device = GamepadDevice(axes=[2, 0], invert=[False, True], dead_zone=0.2,
                           joystick=FakeStick([0.6, 0.0, 0.1]))
    window = window_of(device, 2)
    assert device.command().round(6).tolist() == [0.0, -0.5]
    pygame.event.post(pygame.event.Event(pygame.JOYBUTTONDOWN, button=7, instance_id=0, joy=0))
    assert window.tick(None).requests() == ["pause"]


def test_gamepad_bad_options_are_refused():
    with pytest.raises(IODAError, match="dead_zone"):
        GamepadDevice(dead_zone=1.0)
    with pytest.raises(IODAError, match="unknown requests"):
        GamepadDevice(buttons={"jump": 1})


def test_scripted_keys_arrive_at_their_frames_on_matching_screens_only(window_of):
    log = [{"screen": "episode/*", "frame": 1, "down": "right"},
           {"screen": "episode/*", "frame": 3, "up": "right"},
           {"screen": "questions/*", "frame": 0, "down": "left"}]
    device = ScriptedDevice(log)
    window = window_of(device, 1)
    commands = []
    for _ in range(5):
        window.tick(None)
        commands.append(device.command()[0])
    assert commands == [0.0, 1.0, 1.0, 0.0, 0.0]
    # what the window recorded is the replayable part of the script
    assert window.key_log == [{"screen": "episode/test", "frame": 1, "down": "right"},
                              {"screen": "episode/test", "frame": 3, "up": "right"}]


def test_key_log_entries_are_checked():
    with pytest.raises(IODAError, match="exactly one of 'down' or 'up'"):
        load_key_log([{"frame": 0, "down": "a", "up": "a"}])
    with pytest.raises(IODAError, match="frame must be an integer"):
        load_key_log([{"frame": -1, "down": "a"}])
    with pytest.raises(IODAError, match="unknown keys"):
        load_key_log([{"frame": 0, "down": "a", "when": 3}])
    assert load_key_log([{"frame": 2, "up": "a"}])[0].screen == "*"


def test_real_time_ticks_keep_the_frame_deadline_and_time_events_on_arrival(window_of):
    import time

    device = ScriptedDevice([{"screen": "*", "frame": 0, "down": "right", "at": 0.5}])
    window = window_of(device, 1)
    start = time.perf_counter()
    frame = window.tick(start + 0.1)
    end = time.perf_counter()
    assert end >= start + 0.1  # the frame is not cut short
    assert len(frame.key_times) == 1 and start + 0.03 <= frame.key_times[0] <= end
    assert np.array_equal(device.command(), [1.0])
