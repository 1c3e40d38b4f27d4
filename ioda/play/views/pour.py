"""The pour view: the MuJoCo scene and, beside it, each bin's scale reading against 68 g."""

from __future__ import annotations

from typing import Any

import numpy as np
import pygame

from ioda.core.task import Trial
from ioda.play.views import View
from ioda.play.window import ACCENT, DIM, TEXT

BAR = (90, 170, 110)
OVER = (235, 150, 60)


class PourView(View):
    """Pour-v0 in the window: the side camera, and the bins' scales as bars with the 68 g target.

    Args:
        reading: the info key shown as the scales: ``scale_g`` (the force sensors, as the
            study's scales) or ``bin_mass_g`` (beads counted in each bin).
        full_g: the reading at the top of a bar (g).
        target_g: each bin's target, drawn as a line (g); the pour task's is 68 g
            (``BIN_TARGET_G``).
    """

    def __init__(self, reading: str = "scale_g", full_g: float = 120.0, target_g: float = 68.0):
        self.reading, self.full_g, self.target_g = reading, float(full_g), float(target_g)

    def status(self, obs, info: dict[str, Any], trial: Trial | None) -> list[str]:
        lines = [f"wrist roll {info.get('roll_deg', float('nan')):+.0f} deg"]
        if "beads_in_cup" in info:
            lines.append(f"beads in the cup {int(info['beads_in_cup'])}")
        if info.get("spilling"):
            lines.append("!beads are leaving the cup")
        return lines

    def panel(self, window, y: int, obs, info: dict[str, Any], trial: Trial | None) -> int:
        readings = np.asarray(info.get(self.reading, ()), dtype=np.float64)
        if not len(readings):
            return y
        left = window.panel_rect.left + 16
        y = window.text(f"scales (g), target {self.target_g:g} g each", (left, y + 8), "small", DIM)
        width = window.panel_width - 32
        height = 120
        slot = width / len(readings)
        base = y + height
        target_y = base - round(min(self.target_g / self.full_g, 1.0) * height)
        for i, grams in enumerate(readings):
            x = left + round(i * slot) + 4
            bar = round(min(max(grams, 0.0) / self.full_g, 1.0) * height)
            colour = OVER if grams > self.target_g + 10 else BAR
            pygame.draw.rect(window.surface, (60, 64, 72), (x, y, round(slot) - 8, height))
            pygame.draw.rect(window.surface, colour, (x, base - bar, round(slot) - 8, bar))
            window.text(f"{round(grams):d}", (x, base + 4), "small", TEXT)
        pygame.draw.line(window.surface, ACCENT, (left, target_y), (left + width, target_y), 2)
        return base + 28

    def instructions(self) -> str:
        return ("The robot carries a cup of beads along the flower bed, as in the carries you "
                "watched. You roll its wrist (left/right arrow keys, Shift for fine control) to "
                "water the five flowers as evenly as possible, 68 g each, using as many beads "
                "as you can. The trial ends when the robot reaches its goal or after 60 s.")
