"""Gymnasium's continuous LunarLander-v3 on flat ground, with a landing target for the user.

[LanderEnv][ioda.tasks.lander.env.LanderEnv] is gymnasium's own ``LunarLander`` class
(``continuous=True``: action 0 is the main engine, action 1 the side engines), its physics,
observation, reward and termination unchanged, with two additions:

- **flat ground** (``flat=True``, the default): the random hills beside the pad are
  replaced, after each reset, by ground at the pad's height. Off the pad the lander then
  lands on the same ground as on it, so where it lands is the user's choice alone (with
  gymnasium's hills, an off-pad landing is also a landing on a slope);
- **a target**: ``reset(options={"target": x})`` sets where the user wants to land (in
  the observation's x units: the pad spans ``[-0.2, 0.2]``, the world ``[-1, 1]``), drawn
  as a green flag by ``render``. The policy never sees it: it is not in the observation.

``info`` holds ``target``, ``crashed`` (the body touched the ground, or the lander left
the world's sides), ``landed`` (at rest on both legs, not crashed) and ``main_power`` (the
main engine's throttle this step, 0 when off: the fuel measure).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.envs.box2d.lunar_lander import (
    LEG_DOWN,
    SCALE,
    VIEWPORT_H,
    VIEWPORT_W,
    LunarLander,
)

from ioda.core.errors import IODAError

WORLD_W = VIEWPORT_W / SCALE
WORLD_H = VIEWPORT_H / SCALE
PAD_HALF_WIDTH = 0.2
"""Half the pad's width in observation x units (the pad spans chunks 4 to 6 of 10)."""
FPS = 50
"""LunarLander's control rate: one step is 1/50 s of simulated time."""


def to_world_x(x: float) -> float:
    """World x (metres of the Box2D world) of an observation x."""
    return (float(x) + 1.0) * WORLD_W / 2


class LanderEnv(LunarLander):
    """Continuous LunarLander on flat ground, with the user's landing target.

    Args:
        render_mode: ``None`` or ``"rgb_array"`` (``"human"`` opens gymnasium's window).
        flat: replace the hills beside the pad with flat ground at the pad's height.
        target: the default landing target (observation x), used when a reset gives none.

    Example:
        >>> env = LanderEnv()
        >>> obs, info = env.reset(seed=0, options={"target": 0.5})
        >>> obs.shape, info["target"]
        ((8,), 0.5)
    """

    metadata = {**LunarLander.metadata, "render_modes": ["human", "rgb_array"]}

    def __init__(self, render_mode: str | None = None, flat: bool = True, target: float = 0.0):
        super().__init__(render_mode=render_mode, continuous=True)
        self.flat = bool(flat)
        self.default_target = _check_target(target)
        self.target = self.default_target

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset as LunarLander does (same seed, same start), then flatten and set the target."""
        options = dict(options or {})
        target = options.pop("target", self.default_target)
        if options:
            raise IODAError(f"LanderEnv.reset options take only 'target', got {sorted(options)}")
        self.target = _check_target(target)
        obs, _ = super().reset(seed=seed)
        if self.flat:
            self._flatten()
        return obs, self._info(0.0)

    def step(self, action):
        action = np.asarray(action, dtype=np.float32)
        obs, reward, terminated, truncated, _ = super().step(action)
        throttle = float(action[0])
        power = (np.clip(throttle, 0.0, 1.0) + 1.0) * 0.5 if throttle > 0.0 else 0.0
        return obs, reward, terminated, truncated, self._info(power)

    def _info(self, power: float) -> dict[str, Any]:
        x = (self.lander.position.x - WORLD_W / 2) / (WORLD_W / 2)
        crashed = bool(self.game_over or abs(x) >= 1.0)
        legs = all(leg.ground_contact for leg in self.legs)
        return {"target": self.target, "crashed": crashed,
                "landed": bool(not crashed and not self.lander.awake and legs),
                "main_power": float(power)}

    def _flatten(self) -> None:
        """Replace the terrain with flat ground at the pad's height (the lander is still high)."""
        self.world.DestroyBody(self.moon)
        y = self.helipad_y
        self.moon = self.world.CreateStaticBody()
        self.moon.CreateEdgeFixture(vertices=[(0, 0), (WORLD_W, 0)], density=0, friction=0.1)
        self.moon.CreateEdgeFixture(vertices=[(0, y), (WORLD_W, y)], density=0, friction=0.1)
        self.moon.color1 = self.moon.color2 = (0.0, 0.0, 0.0)
        self.sky_polys = [[(0, y), (WORLD_W, y), (WORLD_W, WORLD_H), (0, WORLD_H)]]

    def render(self):
        """LunarLander's picture, with the user's target as a green flag (``rgb_array``)."""
        frame = super().render()
        if frame is None:
            return None
        frame = np.array(frame)
        col = int(round(to_world_x(self.target) * SCALE))
        ground = VIEWPORT_H - int(round(self.helipad_y * SCALE))
        left, right = max(col - 1, 0), min(col + 2, VIEWPORT_W)
        frame[max(ground - 45, 0):ground, left:right] = (40, 200, 60)
        flag = frame[max(ground - 45, 0):max(ground - 33, 0), col:min(col + 20, VIEWPORT_W)]
        flag[...] = (40, 200, 60)
        return frame


def _check_target(target) -> float:
    value = float(target)
    if not -0.95 <= value <= 0.95:
        raise IODAError(f"a landing target must lie in [-0.95, 0.95] (observation x; the pad "
                        f"spans [-{PAD_HALF_WIDTH}, {PAD_HALF_WIDTH}]), got {target!r}")
    return value


#: The ground's height in observation y: the legs touch at about 0 on the pad's level.
GROUND_Y = -LEG_DOWN / SCALE / (WORLD_H / 2)
