"""Fitted artefacts are built once and reused from a cache keyed by what determines them."""

import numpy as np

import ioda
from ioda.core.cache import ArtefactCache
from ioda.core.synthetic import far_states, trajectories


def test_second_build_loads_detector_and_index_from_the_cache(tmp_path):
    history = trajectories(800, 3, seed=0)
    cache = ArtefactCache(tmp_path)
    params = {"epochs": 3}
    first = ioda.build(history, "deep_svdd", "l1", "faiss", detector_params=params, cache=cache)
    second = ioda.build(history, "deep_svdd", "l1", "faiss", detector_params=params, cache=cache)
    assert first.cache_hits == [] and sorted(second.cache_hits) == ["detector", "search"]
    far = far_states(history, 5)
    for a, b in zip(first.imagine(far), second.imagine(far), strict=True):
        if isinstance(a, dict):
            np.testing.assert_array_equal(a["index"], b["index"])
            np.testing.assert_allclose(a["score"], b["score"])
        else:
            np.testing.assert_array_equal(a, b)


def test_other_parameters_or_history_miss_the_cache(tmp_path):
    history = trajectories(500, 3, seed=0)
    cache = ArtefactCache(tmp_path)
    ioda.build(history, "deep_svdd", "l1", "kdtree", detector_params={"epochs": 2}, cache=cache)
    other_params = ioda.build(history, "deep_svdd", "l1", "kdtree", detector_params={"epochs": 3},
                              cache=cache)
    other_history = ioda.build(trajectories(500, 3, seed=1), "deep_svdd", "l1", "kdtree",
                               detector_params={"epochs": 2}, cache=cache)
    assert other_params.cache_hits == [] and other_history.cache_hits == []
    assert len(list((tmp_path / "detector").glob("*.npz"))) == 3


def test_a_corrupt_cached_index_is_refused(tmp_path):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    ioda.build(history, "iforest", "l2", "faiss", cache=cache)
    (entry,) = (tmp_path / "search").glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:200])
    try:
        ioda.build(history, "iforest", "l2", "faiss", cache=cache)
    except ioda.IODAError as exc:
        assert "not a readable faiss index file" in str(exc)
    else:
        raise AssertionError("a truncated cache entry must be refused")


def test_a_cached_index_over_an_embedding_of_another_width_loads(tmp_path):
    history = trajectories(400, 3, seed=0)
    cache = ArtefactCache(tmp_path)
    params = {"epochs": 2, "embed_dim": 5}
    first = ioda.build(history, "knn", "learned", "faiss", metric_params=params, cache=cache)
    second = ioda.build(history, "knn", "learned", "faiss", metric_params=params, cache=cache)
    assert sorted(second.cache_hits) == ["metric", "search"]
    far = far_states(history, 4)
    np.testing.assert_array_equal(first.imagine(far)[2]["index"], second.imagine(far)[2]["index"])


def test_a_progress_bar_does_not_force_a_refit(tmp_path):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    ioda.build(history, "deep_svdd", "l1", "kdtree", detector_params={"epochs": 2}, cache=cache)
    again = ioda.build(history, "deep_svdd", "l1", "kdtree", cache=cache,
                       detector_params={"epochs": 2, "progress": True})
    assert again.provenance["cache_hits"] == ["detector"]


def test_only_plugins_that_declare_cacheable_are_cached(tmp_path):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    for _ in range(2):
        step = ioda.build(history, "iforest", "mahalanobis", "kdtree", cache=cache)
    assert step.provenance["cache_hits"] == [] and not any(tmp_path.iterdir())
