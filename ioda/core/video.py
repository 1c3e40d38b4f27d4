"""The one video writer (RGB frames to a looping GIF, written whole or not at all) and the
one wrapper that records an env's frames."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

from ioda.core.errors import IODAError
from ioda.core.files import atomic_path
from ioda.core.validation import check_float

MIN_FRAME_MS = 20
"""The shortest frame a GIF shows as written (viewers slow shorter frames down to 100 ms)."""


def save_video(frames: Sequence[np.ndarray], path: str | os.PathLike, fps: float) -> Path:
    """Write RGB ``frames`` to the looping GIF ``path`` at ``fps``, whole or not at all.

    Each frame lasts ``1000 / fps`` ms, rounded, and at least `MIN_FRAME_MS`. The file
    appears only once it is complete (through [atomic_path][ioda.core.files.atomic_path]),
    so a reader never sees half a video; missing parent folders are created.

    Args:
        frames: ``(height, width, 3)`` arrays, cast to uint8.
        path: the ``.gif`` to write.
        fps: frames per second, > 0.

    Returns:
        ``path``.

    Raises:
        IODAError: for no frames or an ``fps`` that is not a positive number.
    """
    fps = check_float("fps", fps, low=0, low_open=True)
    if len(frames) == 0:
        raise IODAError(f"save_video got no frames for {str(path)!r}; there is nothing to write")
    from PIL import Image  # here, not at the top: `import ioda` stays light

    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    path = Path(path)
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(MIN_FRAME_MS, round(1000 / fps)), loop=0)
    return path


class Frames(gym.Wrapper):
    """Render every ``every``-th step of the wrapped env (and the reset) into ``frames``.

    Example:
        >>> import gymnasium as gym
        >>> env = Frames(gym.make("CartPole-v1"), every=2)
        >>> _ = env.reset(seed=0)
        >>> for _ in range(4):
        ...     _ = env.step(0)
        >>> len(env.frames), env.frames[0].ndim
        (3, 3)
    """

    def __init__(self, env, every: int = 2):
        super().__init__(env)
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise IODAError(f"every={every!r} must be a positive number of steps")
        self.every, self.frames, self._k = every, [], 0
        env.unwrapped.render_mode = "rgb_array"

    def reset(self, **kwargs):
        out = self.env.reset(**kwargs)
        self.frames, self._k = [self.env.unwrapped.render()], 0
        return out

    def step(self, action):
        out = self.env.step(action)
        self._k += 1
        if self._k % self.every == 0:
            self.frames.append(self.env.unwrapped.render())
        return out
