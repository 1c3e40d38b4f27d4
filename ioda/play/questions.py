"""The post-condition questionnaire: one Likert item per screen, answered in the window.

Keys: the digits ``1`` .. ``scale`` pick an answer, ``left``/``right`` move it, a click on
a box picks it; ``return`` confirms (only once an answer is picked); ``escape`` quits.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass

import pygame

from ioda.core.errors import IODAError
from ioda.core.validation import check_int
from ioda.play.live import Quit
from ioda.play.window import ACCENT, BACKGROUND, DIM, PANEL, TEXT, Window

ID = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Question:
    """One Likert item.

    Attributes:
        id: its column name in the results (``q_<id>``): letters, digits, underscores.
        text: the question as the participant reads it.
        low: the label of answer 1.
        high: the label of the highest answer.
    """

    id: str
    text: str
    low: str = ""
    high: str = ""

    def __post_init__(self):
        if not ID.match(str(self.id)):
            raise IODAError(f"question id {self.id!r} must start with a letter and hold only letters, "
                            "digits and underscores (it becomes the column q_<id>)")
        if not str(self.text).strip():
            raise IODAError(f"question {self.id!r} has no text")


def ask(window: Window, question: Question, scale: int, label: str, realtime: bool = True,
        progress: str = "") -> tuple[int, float]:
    """Show ``question`` until it is answered; the answer (1 .. ``scale``) and the seconds it took."""
    scale = check_int("the Likert scale's points", scale, low=2, high=10)
    window.start(label)
    choice: int | None = None
    t0 = time.perf_counter()
    digits = {str(i): i for i in range(1, scale + 1)}
    while True:
        boxes = _draw(window, question, scale, choice, progress)
        frame = window.tick(time.perf_counter() + 1 / 30 if realtime else None)
        for item in frame.inputs:
            if item.kind == "request" and item.value == "quit":
                raise Quit
            if item.kind == "key":
                name = item.value.removeprefix("[").removesuffix("]")  # keypad digits: "[5]"
                if name in digits:
                    choice = digits[name]
                elif item.value == "left":
                    choice = max(1, (choice or 2) - 1)
                elif item.value == "right":
                    choice = min(scale, (choice or 0) + 1)
            elif item.kind == "click":
                hit = [i for i, box in enumerate(boxes, 1) if box.collidepoint(item.value)]
                choice = hit[0] if hit else choice
            elif item.kind == "request" and item.value == "finish" and choice is not None:
                return choice, time.perf_counter() - t0


def _draw(window: Window, question: Question, scale: int, choice: int | None,
          progress: str) -> list[pygame.Rect]:
    w = window
    w.surface.fill(BACKGROUND)
    rect = w.surface.get_rect().inflate(-120, -120)
    if progress:
        w.text(progress, (rect.left, rect.top), "text", DIM)
    y = w.wrapped(question.text, rect, "title", y=rect.top + 40)
    size = min(70, (rect.width - 12 * (scale - 1)) // scale)
    total = scale * size + (scale - 1) * 12
    left = rect.centerx - total // 2
    top = y + 60
    boxes = []
    for i in range(1, scale + 1):
        box = pygame.Rect(left + (i - 1) * (size + 12), top, size, size)
        pygame.draw.rect(w.surface, ACCENT if i == choice else PANEL, box, border_radius=8)
        label = w.fonts["large"].render(str(i), True, BACKGROUND if i == choice else TEXT)
        w.surface.blit(label, label.get_rect(center=box.center))
        boxes.append(box)
    w.text(question.low, (boxes[0].left, top + size + 10), "text", DIM)
    high = w.fonts["text"].render(question.high, True, DIM)
    w.surface.blit(high, (boxes[-1].right - high.get_width(), top + size + 10))
    w.text(f"press 1-{scale} (or left/right, or click), then Return", (rect.left, rect.bottom - 24),
           "text", DIM)
    w.flip()
    return boxes
