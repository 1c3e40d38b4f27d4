"""Every built-in plugin parameter is checked for type and range at fit, before any native
call: a bad value is an IODAError naming the plugin, the parameter and the value."""

import subprocess
import sys

import numpy as np
import pytest

import ioda
from ioda.core.synthetic import trajectories
from ioda.core.validation import check_float, check_int, check_ints


@pytest.fixture(scope="module")
def history():
    return trajectories(120, 3, steps=40, seed=0)


# (kind, plugin, params, what the message must name)
BAD = [
    ("detector", "knn", {"k": True}, r"knn: k must be an integer in \[1, 119\], got True"),
    ("detector", "knn", {"k": 2.0}, "k must be an integer"),
    ("detector", "knn", {"k": 0}, "k must be an integer"),
    ("detector", "knn", {"k": 120}, r"in \[1, 119\]"),
    ("detector", "knn", {"calibration_size": 0}, "calibration_size must be an integer >= 1"),
    ("detector", "knn", {"seed": -1}, "seed must be an integer"),
    ("detector", "knn", {"metric": 3}, "metric must be a non-empty string"),
    ("detector", "knn", {"quantile": True}, "quantile must be a finite number in \\(0, 1\\]"),
    ("detector", "knn", {"quantile": "abc"}, "quantile must be a finite number"),
    ("detector", "knn", {"quantile": float("nan")}, "quantile must be a finite number"),
    ("detector", "knn", {"quantile": 0.0}, "quantile must be"),
    ("detector", "deep_svdd", {"epochs": 0}, "deep_svdd: epochs must be an integer >= 1, got 0"),
    ("detector", "deep_svdd", {"epochs": True}, "epochs must be an integer"),
    ("detector", "deep_svdd", {"hidden_dims": (0,)}, "hidden_dims must be a list of at least 1"),
    ("detector", "deep_svdd", {"hidden_dims": ()}, "hidden_dims must be a list of at least 1"),
    ("detector", "deep_svdd", {"hidden_dims": (8.5,)}, "hidden_dims must be"),
    ("detector", "deep_svdd", {"hidden_dims": 8}, "hidden_dims must be"),
    ("detector", "deep_svdd", {"batch_size": 0}, "batch_size must be an integer >= 1"),
    ("detector", "deep_svdd", {"lr": 0.0}, r"lr must be a finite number > 0"),
    ("detector", "deep_svdd", {"lr": float("inf")}, r"lr must be a finite number > 0"),
    ("detector", "deep_svdd", {"weight_decay": -1e-3}, "weight_decay must be a finite number >= 0"),
    ("detector", "deep_svdd", {"progress": "yes"}, "progress must be True or False"),
    ("detector", "iforest", {"n_estimators": 0}, "iforest: n_estimators must be an integer >= 1"),
    ("detector", "iforest", {"max_samples": True}, "max_samples must be an integer"),
    ("detector", "iforest", {"max_samples": 0.5}, "max_samples must be an integer"),
    ("detector", "pyod", {"model": ""}, "pyod: model must be a non-empty string"),
    ("detector", "pyod", {"model": "NoSuchModel"}, "no PyOD detector class named 'NoSuchModel'"),
    ("detector", "pyod", {"params": [1, 2]}, "params must be None or a mapping"),
    ("detector", "pyod", {"params": {"n_neighbors": 0, "bogus": 1}}, "bad params for PyOD"),
    ("metric", "l1", {"axes": [0.7]}, "l1: axes must be a list of at least 1 distinct integers"),
    ("metric", "l1", {"axes": "01"}, "axes must be"),
    ("metric", "l2", {"axes": [True]}, "axes must be"),
    ("metric", "l2", {"axes": [0, 0]}, "distinct"),
    ("metric", "l2", {"axes": [3]}, r"integers in \[0, 2\]"),
    ("metric", "l1", {"axes": []}, "at least 1"),
    ("metric", "mahalanobis", {"reg": float("nan")}, "mahalanobis: reg must be a finite number >= 0"),
    ("metric", "mahalanobis", {"reg": -1.0}, "reg must be"),
    ("metric", "learned", {"epochs": True}, "learned: epochs must be an integer >= 1"),
    ("metric", "learned", {"hidden_dims": (0,)}, "hidden_dims must be"),
    ("metric", "learned", {"window": 0}, "window must be an integer >= 1"),
    ("metric", "learned", {"embed_dim": 1.5}, "embed_dim must be an integer"),
    ("metric", "learned", {"lr": float("nan")}, "lr must be a finite number > 0"),
    ("metric", "learned", {"action_weight": 2.0}, r"action_weight must be a finite number in \[0, 1\]"),
    ("metric", "learned", {"weight_decay": float("inf")}, "weight_decay must be a finite number"),
    ("search", "kdtree", {"leafsize": 0}, "kdtree: leafsize must be an integer >= 1"),
    ("search", "brute", {"chunk_elements": 0}, "brute: chunk_elements must be an integer >= 1"),
    ("search", "faiss", {"index": "ivf"}, r"index must be one of \['flat', 'hnsw'\]"),
    ("search", "faiss", {"index": "hnsw", "m": 1}, r"faiss: m must be an integer in \[2, 4096\], got 1"),
    ("search", "faiss", {"index": "hnsw", "m": True}, "m must be an integer"),
    ("search", "faiss", {"index": "hnsw", "ef_search": 0}, "ef_search must be an integer"),
    ("search", "faiss", {"index": "hnsw", "ef_construction": -1}, "ef_construction must be"),
    ("search", "faiss", {"threads": 0}, "threads must be an integer"),
    ("search", "faiss", {"recall_queries": -1}, "recall_queries must be an integer"),
]


def _fit(kind, name, params, history):
    obj = ioda.create(kind, name, **params)
    if kind == "search":
        return obj.fit(history.states, ioda.create("metric", "l2").fit(history.states))
    return obj.fit(history.states)


@pytest.mark.parametrize(("kind", "name", "params", "match"), BAD,
                         ids=[f"{b[1]}-{'-'.join(f'{k}={v!r}' for k, v in b[2].items())}" for b in BAD])
def test_a_bad_parameter_is_an_iodaerror_at_fit(history, kind, name, params, match):
    obj = ioda.create(kind, name, **params)  # __init__ only stores (scikit-learn)
    assert all(obj.get_params()[k] is v for k, v in params.items())
    with pytest.raises(ioda.IODAError, match=match):
        _fit(kind, name, params, history)


def test_a_bad_parameter_through_build_fails_before_fitting_anything(history):
    with pytest.raises(ioda.IODAError, match="knn: k must be"):
        ioda.build(history, "knn", "l1", "kdtree", detector_params={"k": True})


def test_hnsw_with_m_0_is_an_error_not_an_abort():
    """faiss aborts the whole process (SIGABRT) on an HNSW graph of degree 0."""
    code = ("import numpy as np, ioda\n"
            "h = ioda.History(np.random.default_rng(0).normal(size=(50, 2)))\n"
            "try:\n"
            "    ioda.build(h, 'knn', 'l2', 'faiss', search_params={'index': 'hnsw', 'm': 0})\n"
            "except ioda.IODAError as exc:\n"
            "    print('refused:', exc)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "refused: faiss: m must be an integer in [2, 4096], got 0" in run.stdout


def test_good_parameters_of_numpy_types_are_accepted(history):
    ioda.create("detector", "knn", k=np.int64(3), quantile=np.float32(0.9)).fit(history.states)
    ioda.create("metric", "l1", axes=np.array([2, 0])).fit(history.states)
    ioda.create("metric", "l1", axes=(1,)).fit(history.states)


@pytest.mark.parametrize("value", [True, np.bool_(False), 1.0, "1", None, float("nan")])
def test_a_bool_or_float_is_never_an_int(value):
    with pytest.raises(ioda.IODAError, match="must be an integer"):
        check_int("n", value, low=0)


def test_the_helpers_name_the_owner_value_and_range():
    with pytest.raises(ioda.IODAError, match=r"^faiss: m must be an integer in \[2, 8\], got 9 \(int\)$"):
        check_int("m", 9, low=2, high=8, owner="faiss")
    with pytest.raises(ioda.IODAError, match=r"q must be a finite number in \(0, 1\), got 1 \(int\)"):
        check_float("q", 1, low=0, high=1, low_open=True, high_open=True)
    assert check_float("q", 1, low=0, high=1) == 1.0 and check_int("k", np.int32(4), high=4) == 4
    assert check_ints("axes", [1, 0], low=0, high=1, distinct=True) == (1, 0)
    with pytest.raises(ioda.IODAError, match="got 0.9"):
        check_ints("axes", 0.9)


# -- a refusal names the plugin that refuses ------------------------------------------


def _iforest_bad_seed(states):
    from ioda.plugins.detectors.iforest import IForest

    IForest(seed=-1).fit(states())


def _learned_bad_lr(states):
    from ioda.plugins.metrics.learned import Learned

    Learned(lr=0.0).fit(states())


def _brute_overflowing_history(states):
    from ioda.plugins.metrics.lp import L2
    from ioda.plugins.searches.brute import BruteForce

    BruteForce().fit(1e200 * states(), L2().fit(states()))


@pytest.mark.parametrize(("refused", "message"), [
    (_iforest_bad_seed, r"^iforest: seed must be an integer"),
    (_learned_bad_lr, r"^learned: lr must be a finite number > 0, got 0\.0"),
    (_brute_overflowing_history, r"^brute: the history spans up to"),
])
def test_a_refusal_names_the_plugin_that_refuses(refused, message, random_states):
    """Mutations: `owner=self` dropped from the seed, `lr` and span checks (the message
    would no longer say which plugin refused)."""
    with pytest.raises(ioda.IODAError, match=message):
        refused(random_states)
