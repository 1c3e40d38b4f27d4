"""The Likert screen: digits, arrows and clicks choose; Return confirms only a chosen answer."""

import pygame
import pytest

from ioda.core.errors import IODAError
from ioda.play.devices import ScriptedDevice
from ioda.play.live import Quit
from ioda.play.questions import Question, _draw, ask
from ioda.play.window import Window

QUESTION = Question("surprise", "I was surprised by the robot's behavior.", "disagree", "agree")


def answer(log, clicks=None, scale=7):
    window = Window(ScriptedDevice(log))
    tick = window.tick

    def ticked(deadline):
        for frame, box in (clicks or {}).items():
            if window.frame == frame:
                centre = _draw(window, QUESTION, scale, None, "")[box - 1].center
                pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=centre, button=1))
        return tick(deadline)

    window.tick = ticked
    try:
        return ask(window, QUESTION, scale, "questions/x/surprise", realtime=False)[0]
    finally:
        window.close()


def test_a_digit_then_return_answers():
    assert answer([{"frame": 0, "down": "return"}, {"frame": 1, "down": "4"},
                   {"frame": 2, "down": "return"}]) == 4


def test_arrows_move_the_answer_within_the_scale():
    log = [{"frame": f, "down": "right"} for f in range(1, 9)] + [{"frame": 9, "down": "left"},
                                                                  {"frame": 10, "down": "return"}]
    assert answer(log, scale=5) == 4  # right x 8 stops at 5; left once


def test_a_click_on_a_box_chooses_it():
    assert answer([{"frame": 3, "down": "return"}], clicks={1: 6}) == 6


def test_escape_quits_and_a_bad_scale_is_refused():
    with pytest.raises(Quit):
        answer([{"frame": 1, "down": "escape"}])
    with pytest.raises(IODAError, match=r"Likert scale.s points must be an integer in \[2, 10\], got 11"):
        answer([], scale=11)
