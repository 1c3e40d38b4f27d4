"""How a task looks in the window: its scene and the marks a person needs.

A view is chosen per task by the ``view`` config group (``ioda/conf/view/<task>.yaml``, a
``_target_`` node); a task without one gets this base [View][ioda.play.views.View], which
shows ``env.render()`` and nothing else. A view for a new task is a subclass with any of
these methods overridden:

* [scene][ioda.play.views.View.scene]: the task's picture (an RGB array);
* [draw][ioda.play.views.View.draw]: marks over it (nav2d's subgoals, the path so far);
* [status][ioda.play.views.View.status] and [panel][ioda.play.views.View.panel]: text and
  gauges in the panel (pour's scale readings);
* [instructions][ioda.play.views.View.instructions]: what the person does, in a sentence.

How to reset the env to the start of an episode of D, for the study's replays, is the
task's own [replay_options][ioda.Task.replay_options].
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.task import Trial


class View:
    """The default view: the env's own ``render()``, no marks, no replay."""

    def prepare(self, env) -> None:
        """Make ``env`` render RGB arrays (the built-in envs take ``render_mode`` as an attribute)."""
        base = env.unwrapped
        if base.render_mode is None:
            modes = base.metadata.get("render_modes", [])
            if "rgb_array" not in modes:
                raise IODAError(f"{type(base).__name__} cannot render RGB arrays (its render_modes "
                                f"are {modes}); ioda-play needs 'rgb_array'")
            base.render_mode = "rgb_array"

    def reset(self) -> None:
        """A new episode starts (forget its marks)."""

    def scene(self, env) -> np.ndarray:
        """The scene, an ``(h, w, 3)`` uint8 array."""
        return env.unwrapped.render()

    def draw(self, window, rect, env, obs, info: dict[str, Any], trial: Trial | None) -> None:
        """Draw marks over the scene, which fills ``rect`` of ``window.surface``."""

    def status(self, obs, info: dict[str, Any], trial: Trial | None) -> list[str]:
        """Lines for the panel (``!`` first: an alert)."""
        return []

    def panel(self, window, y: int, obs, info: dict[str, Any], trial: Trial | None) -> int:
        """Draw gauges in the panel from ``y``; returns the y below them."""
        return y

    def instructions(self) -> str:
        """What the person does, for the first screen."""
        return ("Drive your axes with the arrow keys (hold Shift for fine control); the robot "
                "drives the rest.")
