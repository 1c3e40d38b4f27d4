"""The lander's continuous score: where it came down, how softly, on how much fuel and time.

Binary success (at rest on both legs within ``radius`` of the target, not crashed) hides
near misses and wasted fuel. An episode's score, in [0, 1], multiplies four parts:

``score = (1 - crashed) * proximity * softness * economy``

- ``proximity = clip(1 - |x_T - target| / 0.5, 0, 1)``: 1 on the target, 0 half the
  world's half-width away (``x_T``: the last observed x);
- ``softness = 0.5 + 0.5 * clip(1 - v_touch / 1.0, 0, 1)`` once at rest on both legs
  (``v_touch``: the speed, in observation units, the step before a leg first touched);
  0.5 while still flying at the end (it never landed);
- ``economy = 1 - 0.25 * fuel - 0.25 * time``: ``fuel`` the main engine's throttle summed
  over the episode over ``max_steps`` (full throttle throughout: 1), ``time`` the steps
  over ``max_steps``.

A crash scores 0; a soft, quick landing on the target about 0.9.
"""

from __future__ import annotations

import numpy as np

PROXIMITY_SCALE = 0.5
TOUCH_SPEED_SCALE = 1.0


def touchdown_speed(observations: np.ndarray) -> float:
    """Speed ``|(vx, vy)|`` the step before a leg first touched (NaN if none touched)."""
    obs = np.asarray(observations, dtype=np.float64)
    touched = np.flatnonzero((obs[:, 6] > 0) | (obs[:, 7] > 0))
    if len(touched) == 0:
        return float("nan")
    before = obs[max(int(touched[0]) - 1, 0)]
    return float(np.hypot(before[2], before[3]))


def score(final_x: float, target: float, crashed: bool, landed: bool, touch_speed: float,
          fuel: float, time: float) -> float:
    """The formula above.

    Example:
        >>> round(score(0.5, 0.5, False, True, 0.2, 0.2, 0.4), 3)
        0.765
    """
    if crashed:
        return 0.0
    proximity = float(np.clip(1 - abs(final_x - target) / PROXIMITY_SCALE, 0, 1))
    soft = 0.5
    if landed and np.isfinite(touch_speed):
        soft = 0.5 + 0.5 * float(np.clip(1 - touch_speed / TOUCH_SPEED_SCALE, 0, 1))
    economy = 1 - 0.25 * float(np.clip(fuel, 0, 1)) - 0.25 * float(np.clip(time, 0, 1))
    return proximity * soft * economy
