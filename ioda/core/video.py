"""The one video writer: RGB frames to a looping GIF, written whole or not at all."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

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
