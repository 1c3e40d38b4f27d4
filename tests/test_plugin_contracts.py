"""Every registered plugin passes each named conformance check, reported on its own."""

import pytest

import ioda
from ioda.testing import parametrize_with_checks

PLUGINS = [cls for kind in ("detector", "metric", "search") for cls in ioda.registry(kind).values()]


@parametrize_with_checks(PLUGINS)
def test_registered_plugin(check):
    check()


@parametrize_with_checks([ioda.get_plugin("search", "faiss")(index="hnsw")], min_recall=0.95)
def test_faiss_hnsw(check):
    check()


@parametrize_with_checks([
    ioda.get_plugin("detector", "pyod")(model="KNN", params={}),
    ioda.get_plugin("detector", "pyod")(model="IForest", params={}),
    ioda.get_plugin("detector", "pyod")(model="DeepSVDD", params={"epochs": 5, "verbose": 0}),
])
def test_pyod_adapter_model(check):
    check()


def test_ids_name_the_plugin_and_the_check():
    mark = parametrize_with_checks([ioda.get_plugin("detector", "knn")])
    ids = [param.id for param in mark.args[1]]
    assert "KNN-check_far_states_flagged" in ids
    assert "KNN-check_shared_search_scores_match" in ids  # knn declares shares_search
    assert len(ids) == len(set(ids))


class Constant(ioda.Detector):
    """Scores every state 0: it flags nothing, however far from D."""

    name = "constant"

    def _fit(self, X):
        self.fitted_ = True

    def _score(self, X):
        return X[:, 0] * 0.0


def test_check_detector_names_the_failing_check():
    with pytest.raises(AssertionError, match="check_far_states_score_higher: states far from D"):
        ioda.testing.check_detector(Constant)


def test_only_a_declared_baseline_skips_the_far_state_checks():
    names = {name for name, _ in ioda.testing.detector_checks(ioda.get_plugin("detector", "never"))}
    assert "check_far_states_flagged" not in names and "check_far_states_score_higher" not in names
    assert "check_predict" in names and "check_nan_refused" in names  # the rest still applies
    real = {cls.name for cls in ioda.registry("detector").values() if not cls.baseline}
    assert {"knn", "deep_svdd", "iforest"} <= real  # a real detector is checked on far states

    # Constant ignores the state but does not say so (baseline is False): still checked
    names = {name for name, _ in ioda.testing.detector_checks(Constant)}
    assert "check_far_states_flagged" in names


def test_each_check_is_a_module_function_that_runs_on_its_own():
    from ioda.testing import detectors, metrics, searches

    for module, kind, name in ((detectors, "detector", "knn"), (metrics, "metric", "l1"),
                               (searches, "search", "kdtree")):
        cls = ioda.get_plugin(kind, name)
        for check_name, _ in ioda.testing.plugin_checks(cls):
            assert callable(getattr(module, check_name)), f"{module.__name__}.{check_name}"
    detectors.check_far_states_flagged(ioda.get_plugin("detector", "knn"))
    metrics.check_triangle_inequality(ioda.get_plugin("metric", "l1"), dim=3)
    searches.check_matches_brute_force(ioda.get_plugin("search", "kdtree"), metrics=["l2"])

    with pytest.raises(AssertionError, match="only 0% of far states were flagged OOD"):
        detectors.check_far_states_flagged(Constant)
