"""A plugin installed with an ``ioda`` entry point is found by name; a broken one breaks nothing."""

import sys
import textwrap

import pytest
from fake_distribution import install_distribution

import ioda
from ioda.core import plugins
from ioda.core.synthetic import trajectories


@pytest.fixture
def installed_plugin(tmp_path, monkeypatch):
    """Lay out a minimal installed distribution (as pip would) on sys.path."""
    install_distribution(tmp_path, monkeypatch, "zscore", textwrap.dedent('''
        import numpy as np
        import ioda

        class ZScore(ioda.Detector):
            name = "zscore"

            def _fit(self, X):
                self.mean_, self.std_ = X.mean(0), X.std(0) + 1e-9

            def _score(self, X):
                return np.abs((X - self.mean_) / self.std_).max(1)

        @ioda.hookimpl
        def register_detectors():
            return [ZScore]
    '''), "zscore")
    yield
    sys.modules.pop("ioda_zscore", None)


def test_entry_point_plugin_is_selectable_like_a_builtin(installed_plugin):
    assert "zscore" in ioda.registry("detector")
    assert "deep_svdd" in ioda.registry("detector")
    history = trajectories(300, 2)
    step = ioda.build(history, detector="zscore", metric="l1", search="kdtree")
    _, ood, _ = step.imagine([[40.0, -40.0], list(history.states[10])])
    assert ood.tolist() == [True, False]


@pytest.fixture
def broken_distribution(tmp_path, monkeypatch):
    """An installed distribution whose entry-point module fails to import."""
    install_distribution(tmp_path, monkeypatch, "broken", "import a_module_that_is_not_installed\n",
                         "broken")
    yield
    sys.modules.pop("ioda_broken", None)


@pytest.mark.filterwarnings("ignore::ioda.core.plugins.PluginWarning")
def test_an_entry_point_that_does_not_import_is_reported_and_breaks_nothing(broken_distribution):
    with pytest.warns(plugins.PluginWarning, match="package 'ioda-broken' \\(entry point broken = "
                                                   "ioda_broken\\) was not loaded: ModuleNotFoundError"):
        assert {"deep_svdd", "knn"} <= set(ioda.registry("detector"))
    assert set(ioda.registry("task")) >= {"nav2d", "pour"}
    with pytest.raises(ioda.IODAError, match="unknown detector 'broken'.*not loaded: package 'ioda-broken'"):
        ioda.get_plugin("detector", "broken")
