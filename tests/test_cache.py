"""Fitted artefacts are built once and reused from a cache keyed by what determines them."""

import logging

import numpy as np
import pytest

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


@pytest.mark.parametrize(("kind", "parts"), [
    ("search", ("iforest", "l2", "faiss", {})),
    ("detector", ("deep_svdd", "l1", "kdtree", {"epochs": 1})),
    ("metric", ("knn", "learned", "kdtree", {})),
])
@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_a_damaged_cache_entry_is_evicted_and_refitted_with_a_warning(tmp_path, caplog, kind, parts,
                                                                      damage):
    """Every later job used to fail on one truncated entry; now the first to meet it refits it."""
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    detector, metric, search, params = parts
    options = {"detector_params": params, "metric_params": {"epochs": 1} if metric == "learned" else None}
    fresh = ioda.build(history, detector, metric, search, cache=cache, **options)
    (entry,) = (tmp_path / kind).glob("*.npz")
    whole = entry.read_bytes()
    entry.write_bytes(whole[:200] if damage == "truncate" else b"\x00garbage" * 50)
    with caplog.at_level(logging.WARNING, logger="ioda.cache"):
        again = ioda.build(history, detector, metric, search, cache=cache, **options)
    assert kind not in again.cache_hits
    assert f"cache entry {entry} refused, refitting it" in caplog.text
    assert entry.stat().st_size > 200  # rewritten whole
    third = ioda.build(history, detector, metric, search, cache=cache, **options)
    assert kind in third.cache_hits
    far = far_states(history, 5)
    np.testing.assert_array_equal(fresh.imagine(far)[2]["index"], third.imagine(far)[2]["index"])


def test_an_index_entry_of_an_older_format_is_refitted(tmp_path, caplog):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    ioda.build(history, "iforest", "l2", "faiss", cache=cache)
    (entry,) = (tmp_path / "search").glob("*.npz")
    with np.load(entry) as data:
        arrays = dict(data)
    arrays["format"] = np.array("ioda.faiss.v1")
    np.savez(entry, **arrays)
    with caplog.at_level(logging.WARNING, logger="ioda.cache"):
        step = ioda.build(history, "iforest", "l2", "faiss", cache=cache)
    assert step.cache_hits == [] and "ioda.faiss.v2" in caplog.text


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


def test_a_progress_bar_does_not_force_the_learned_metric_to_retrain(tmp_path):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    ioda.build(history, "knn", "learned", "kdtree", metric_params={"epochs": 1}, cache=cache)
    again = ioda.build(history, "knn", "learned", "kdtree", cache=cache,
                       metric_params={"epochs": 1, "progress": True})
    assert again.provenance["cache_hits"] == ["metric"]


def test_only_plugins_that_declare_cacheable_are_cached(tmp_path):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    for _ in range(2):
        step = ioda.build(history, "iforest", "mahalanobis", "kdtree", cache=cache)
    assert step.provenance["cache_hits"] == [] and not any(tmp_path.iterdir())
