"""The plugin registry: names, errors, and plugins registered at run time."""

import types

import numpy as np
import pytest

import ioda
from ioda.core.plugins import get_plugin_manager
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


def test_two_plugins_claiming_one_name_is_an_error():
    class Impostor(Farthest):
        name = "knn"

    module = types.SimpleNamespace(register_detectors=ioda.hookimpl(lambda: [Impostor]))
    pm = get_plugin_manager()
    pm.register(module, name="impostor")
    try:
        with pytest.raises(ioda.IODAError, match="two plugins claim the detector name 'knn'.*impostor"):
            ioda.registry("detector")
    finally:
        pm.unregister(module)


def test_plugin_of_wrong_base_is_an_error():
    class NotADetector:
        name = "bogus"

    module = types.SimpleNamespace(register_detectors=ioda.hookimpl(lambda: [NotADetector]))
    pm = get_plugin_manager()
    pm.register(module, name="bogus")
    try:
        with pytest.raises(ioda.IODAError, match="'bogus'.*must subclass ioda.Detector"):
            ioda.registry("detector")
    finally:
        pm.unregister(module)
