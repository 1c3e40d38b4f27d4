"""Fixtures: an ioda-bench config composed with the reacher task, and its set-up."""

import pytest
from ioda.bench.compose import compose

FAST = ["task=reacher", "episodes=2", "progress=false", "detector=knn", "task.history_rollouts=40"]


@pytest.fixture
def cfg_of(tmp_path):
    """``cfg_of(*overrides)``: the composed ioda-bench config of the reacher task."""

    def make(*overrides):
        return compose("config", [f"cache_dir={tmp_path / 'cache'}", *FAST, *overrides])

    return make
