"""Live-play tests run a real pygame window under SDL's dummy video driver (no display)."""

import json
import os

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture
def compose_play(tmp_path):
    """Compose the ioda-play config (no waiting for ticks; a cache in tmp_path)."""
    from ioda.bench.compose import compose

    def make(*overrides):
        return compose("play", [f"cache_dir={tmp_path / 'cache'}", "window.realtime=false", *overrides])

    return make


@pytest.fixture
def key_log(tmp_path):
    """Write a key log to a file; its path."""
    count = iter(range(1000))

    def write(entries):
        path = tmp_path / f"keys_{next(count)}.json"
        path.write_text(json.dumps(entries))
        return str(path)

    return write
