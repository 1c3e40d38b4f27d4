"""The nav2d view: the plane, the subgoals in order (as in Fig. 2), the path so far."""

from __future__ import annotations

from typing import Any

import numpy as np
import pygame

from ioda.core.task import Trial
from ioda.play.views import View

SUBGOAL_COLOURS = ((60, 110, 230), (40, 170, 80), (170, 90, 200), (230, 140, 40))
TRAIL = (120, 150, 230)
ROBOT = (20, 40, 120)


class Nav2DView(View):
    """nav2d in the window: the env's picture with the subgoals and the robot's path drawn on.

    Args:
        size: pixels of the env's square picture (scaled to the window).
    """

    def __init__(self, size: int = 480):
        self.size = int(size)
        self._trail: list[tuple[float, float]] = []

    def reset(self) -> None:
        self._trail = []

    def scene(self, env) -> np.ndarray:
        return env.unwrapped.render(size=self.size)

    def draw(self, window, rect, env, obs, info: dict[str, Any], trial: Trial | None) -> None:
        base = env.unwrapped
        plane = base.plane

        def px(point) -> tuple[int, int]:  # as Nav2DEnv.render maps the plane, y upward
            x = rect.left + (point[0] + plane) / (2 * plane) * (rect.width - 1)
            y = rect.top + (plane - point[1]) / (2 * plane) * (rect.height - 1)
            return round(x), round(y)

        self._trail.append((float(obs[0]), float(obs[1])))
        if len(self._trail) > 1:
            pygame.draw.lines(window.surface, TRAIL, False, [px(p) for p in self._trail], 2)
        robot = px(self._trail[-1])
        pygame.draw.circle(window.surface, (255, 255, 255), robot, 9)
        pygame.draw.circle(window.surface, ROBOT, robot, 7)
        layout = None if trial is None else trial.extras.get("layout")
        if layout is None:
            return
        reached = int(getattr(trial.user, "subgoals_reached", 0))
        radius = max(4, round(0.15 / (2 * plane) * rect.width))  # the users' reach radius
        for i, goal in enumerate(layout.subgoals):
            colour = SUBGOAL_COLOURS[i % len(SUBGOAL_COLOURS)]
            centre = px(goal)
            if i < reached:
                pygame.draw.circle(window.surface, (160, 160, 160), centre, radius, 2)
            else:
                pygame.draw.circle(window.surface, colour, centre, radius)
                if i == reached:
                    pygame.draw.circle(window.surface, (250, 200, 60), centre, radius + 4, 3)
        if reached >= len(layout.subgoals):
            pygame.draw.circle(window.surface, (250, 200, 60), px(layout.goal), radius + 4, 3)

    def status(self, obs, info: dict[str, Any], trial: Trial | None) -> list[str]:
        layout = None if trial is None else trial.extras.get("layout")
        if layout is None:
            return []
        reached, n = int(getattr(trial.user, "subgoals_reached", 0)), len(layout.subgoals)
        target = "now the red goal" if reached >= n else f"next: subgoal {reached + 1}"
        return [f"subgoals {reached} / {n}: {target}"]

    def instructions(self) -> str:
        return ("You drive the robot's x (left/right arrow keys, Shift for fine control); the "
                "robot drives y toward the red goal, as in the rollouts you watched. Visit the "
                "subgoals in order (the ringed one is next), then reach the red goal.")
