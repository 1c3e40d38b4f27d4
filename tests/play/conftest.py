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
    from hydra import compose, initialize_config_module

    from ioda.bench.configs import register_plugin_configs

    register_plugin_configs()

    def make(*overrides):
        with initialize_config_module("ioda.conf", version_base="1.3"):
            return compose("play", overrides=[f"cache_dir={tmp_path / 'cache'}", "window.realtime=false",
                                              *overrides])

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
