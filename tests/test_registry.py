"""The plugin registry: names, errors, plugins registered at run time, and broken plugins kept apart."""

import sys
import types

import numpy as np
import pytest

import ioda
from ioda.core.plugins import PluginWarning, get_plugin_manager
from ioda.core.synthetic import trajectories


def test_builtins_are_registered():
    assert {"deep_svdd", "iforest", "knn", "pyod"} <= set(ioda.registry("detector"))
    assert {"l1", "l2", "mahalanobis"} <= set(ioda.registry("metric"))
    assert {"brute", "kdtree", "faiss"} <= set(ioda.registry("search"))


def test_unknown_name_lists_available():
    with pytest.raises(ioda.IODAError, match="unknown detector 'svdd'.*deep_svdd.*iforest"):
        ioda.get_plugin("detector", "svdd")


def test_unknown_kind():
    with pytest.raises(ioda.IODAError, match="unknown plugin kind 'metrics'"):
        ioda.registry("metrics")


def test_unknown_parameter_lists_accepted():
    with pytest.raises(ioda.IODAError, match=r"no parameter\(s\) \['n_trees'\].*n_estimators"):
        ioda.create("detector", "iforest", n_trees=3)


class Farthest(ioda.Detector):
    """Throwaway detector: score is the L-inf distance to the history's mean."""

    name = "throwaway_mean"

    def __init__(self, quantile: float = 0.99):
        super().__init__(quantile=quantile)

    def _fit(self, X):
        self.mean_ = X.mean(0)

    def _score(self, X):
        return np.abs(X - self.mean_).max(1)


@pytest.fixture
def plugin():
    module = types.SimpleNamespace(register_detectors=ioda.hookimpl(lambda: [Farthest]))
    pm = get_plugin_manager()
    pm.register(module, name="throwaway")
    yield module
    pm.unregister(module)


def test_runtime_plugin_is_selectable_by_name(plugin):
    assert ioda.get_plugin("detector", "throwaway_mean") is Farthest
    history = trajectories(300, 3)
    step = ioda.build(history, detector="throwaway_mean", metric="l1", search="brute")
    _, ood, _ = step.imagine(np.full(3, 50.0))
    assert ood.tolist() == [True]


def test_runtime_plugin_gone_after_unregister(plugin):
    get_plugin_manager().unregister(plugin)
    assert "throwaway_mean" not in ioda.registry("detector")
    get_plugin_manager().register(plugin, name="throwaway")


def registered(module_name: str, **hooks):
    """Register a module of hook functions; the context's caller unregisters it."""
    module = types.SimpleNamespace(**{name: ioda.hookimpl(fn) for name, fn in hooks.items()})
    get_plugin_manager().register(module, name=module_name)
    return module


@pytest.mark.filterwarnings("ignore::ioda.core.plugins.PluginWarning")  # get_plugin warns again
def test_two_plugins_claiming_one_name_are_refused_by_name_and_warned_about():
    class Impostor(Farthest):
        name = "knn"

    module = registered("impostor", register_detectors=lambda: [Impostor])
    try:
        with pytest.warns(PluginWarning, match="two plugins claim the detector name 'knn'.*impostor"):
            detectors = ioda.registry("detector")
        assert "knn" not in detectors and "iforest" in detectors  # no silent override
        with pytest.raises(ioda.IODAError, match="two plugins claim the detector name 'knn'.*"
                                                 "ioda.plugins.detectors.knn.*impostor"):
            ioda.get_plugin("detector", "knn")
    finally:
        get_plugin_manager().unregister(module)


@pytest.mark.filterwarnings("ignore::ioda.core.plugins.PluginWarning")  # get_plugin warns again
def test_plugin_of_wrong_base_is_refused_when_selected():
    class NotADetector:
        name = "bogus"

    module = registered("bogus", register_detectors=lambda: [NotADetector])
    try:
        with pytest.warns(PluginWarning, match="'bogus' from module 'bogus' must subclass ioda.Detector"):
            assert "bogus" not in ioda.registry("detector")
        with pytest.raises(ioda.IODAError, match="'bogus'.*must subclass ioda.Detector"):
            ioda.get_plugin("detector", "bogus")
        assert ioda.get_plugin("detector", "knn").name == "knn"  # the others still work
    finally:
        get_plugin_manager().unregister(module)


@pytest.mark.filterwarnings("ignore::ioda.core.plugins.PluginWarning")  # get_plugin warns again
def test_a_hook_that_raises_is_reported_and_the_others_still_register():
    def register_detectors():
        raise ImportError("No module named 'heavy_dependency'")

    module = registered("ioda_fragile", register_detectors=register_detectors)
    try:
        with pytest.warns(PluginWarning, match=r"module 'ioda_fragile': register_detectors\(\) raised "
                                               "ImportError: No module named 'heavy_dependency'"):
            assert "knn" in ioda.registry("detector")
        with pytest.raises(ioda.IODAError, match="unknown detector 'fragile'.*not loaded: module "
                                                 "'ioda_fragile'.*heavy_dependency"):
            ioda.get_plugin("detector", "fragile")
    finally:
        get_plugin_manager().unregister(module)


def test_a_hook_ioda_does_not_declare_is_reported_not_fatal(monkeypatch):
    from ioda.core import plugins

    module = types.SimpleNamespace(register_detector=ioda.hookimpl(lambda: [Farthest]))  # a typo
    monkeypatch.setattr(plugins, "_pm", None)
    monkeypatch.setattr(plugins, "DEFAULT_PLUGINS", (*plugins.DEFAULT_PLUGINS, "typo_plugin"))
    monkeypatch.setitem(sys.modules, "typo_plugin", module)
    with pytest.warns(PluginWarning, match="module 'typo_plugin' defines the hook 'register_detector', "
                                           "which ioda does not declare.*register_detectors"):
        assert "knn" in ioda.registry("detector")
    plugins._pm = None
