"""The one video writer: a complete GIF or none."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from ioda.core.errors import IODAError
from ioda.core.video import save_video


def frames(n: int, h: int = 6, w: int = 8) -> list[np.ndarray]:
    return [np.full((h, w, 3), 30 * k, dtype=np.uint8) for k in range(n)]


def test_writes_every_frame_at_the_asked_pace(tmp_path):
    path = save_video(frames(3), tmp_path / "sub" / "v.gif", fps=4)
    assert path == tmp_path / "sub" / "v.gif"
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 3 and gif.size == (8, 6)
        assert gif.info["duration"] == 250 and gif.info["loop"] == 0
        gif.seek(2)
        assert np.asarray(gif.convert("RGB"))[0, 0].tolist() == [60, 60, 60]


def test_frames_never_last_less_than_a_viewer_shows(tmp_path):
    with Image.open(save_video(frames(2), tmp_path / "fast.gif", fps=500)) as gif:
        assert gif.info["duration"] == 20


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"frames": []}, "got no frames"),
    ({"fps": 0}, "fps must be a finite number > 0, got 0"),
    ({"fps": float("nan")}, "fps must be a finite number > 0"),
])
def test_bad_input_is_refused_and_writes_nothing(tmp_path, kwargs, match):
    args = {"frames": frames(2), "path": tmp_path / "v.gif", "fps": 10, **kwargs}
    with pytest.raises(IODAError, match=match):
        save_video(**args)
    assert list(tmp_path.iterdir()) == []


def test_a_write_that_fails_halfway_leaves_the_earlier_video_whole(tmp_path, monkeypatch):
    path = save_video(frames(2), tmp_path / "v.gif", fps=10)
    before = path.read_bytes()

    def half_then_fail(self, fp, *args, **kwargs):
        with open(fp, "wb") as f:
            f.write(b"GIF89a half")
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", half_then_fail)
    with pytest.raises(OSError, match="disk full"):
        save_video(frames(3), path, fps=10)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["v.gif"]
