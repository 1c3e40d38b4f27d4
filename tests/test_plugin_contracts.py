"""Every registered plugin passes its public conformance check."""

import pytest

import ioda
from ioda.core.checks import check_detector, check_metric, check_search


@pytest.mark.parametrize("name", list(ioda.registry("detector")))
def test_detector_contract(name):
    params = {"epochs": 5} if name == "deep_svdd" else None
    check_detector(ioda.get_plugin("detector", name), params=params)


@pytest.mark.parametrize("name", list(ioda.registry("metric")))
def test_metric_contract(name):
    check_metric(ioda.get_plugin("metric", name))


@pytest.mark.parametrize("name", list(ioda.registry("search")))
def test_search_contract(name):
    check_search(ioda.get_plugin("search", name))


def test_faiss_hnsw_contract_and_recall():
    check_search(ioda.get_plugin("search", "faiss"), params={"index": "hnsw"}, min_recall=0.95)


@pytest.mark.parametrize("model", ["KNN", "IForest", "DeepSVDD"])
def test_pyod_adapter_models(model):
    params = {"epochs": 5, "verbose": 0} if model == "DeepSVDD" else {}
    check_detector(ioda.get_plugin("detector", "pyod"), params={"model": model, "params": params})
