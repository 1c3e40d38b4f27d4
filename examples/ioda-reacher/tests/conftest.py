"""Fixtures: an ioda-bench config composed with the reacher task, and its set-up."""

import pytest
from hydra import compose, initialize_config_module
from ioda.bench.configs import register_plugin_configs

FAST = ["task=reacher", "episodes=2", "progress=false", "detector=knn", "task.history_rollouts=40"]


@pytest.fixture
def cfg_of(tmp_path):
    """``cfg_of(*overrides)``: the composed ioda-bench config of the reacher task."""
    register_plugin_configs()

    def make(*overrides):
        with initialize_config_module("ioda.conf", version_base="1.3"):
            return compose("config", overrides=[f"cache_dir={tmp_path / 'cache'}", *FAST, *overrides])

    return make
