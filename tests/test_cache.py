"""Fitted artefacts are built once and reused from a cache keyed by what determines them."""

import logging
from pathlib import Path

import numpy as np
import pytest

import ioda
from ioda.core.cache import ArtefactCache, artefact_key, fingerprint, key_params
from ioda.core.synthetic import far_states, trajectories

# -- the key: what determines an artefact --------------------------------------------------


def test_the_cache_key_covers_kind_name_params_and_parents():
    """Mutations that drop one part of the key, or the version, or reorder it."""
    base = artefact_key("search", "faiss", {"m": 32}, "h1", "metric1")
    assert base == artefact_key("search", "faiss", {"m": 32}, "h1", "metric1")
    others = [artefact_key("detector", "faiss", {"m": 32}, "h1", "metric1"),
              artefact_key("search", "kdtree", {"m": 32}, "h1", "metric1"),
              artefact_key("search", "faiss", {"m": 16}, "h1", "metric1"),
              artefact_key("search", "faiss", {"m": 32}, "h2", "metric1"),
              artefact_key("search", "faiss", {"m": 32}, "h1", "metric2"),
              artefact_key("search", "faiss", {"m": 32}, "metric1", "h1"),
              artefact_key("search", "faiss", {"m": 32}, "h1")]
    assert len({base, *others}) == len(others) + 1
    assert len(base) == 64 and int(base, 16) >= 0


def test_the_history_fingerprint_covers_states_shape_and_episodes():
    h = trajectories(200, 2, seed=0)
    h = ioda.History(h.states, h.episode_ids)  # states and episodes only (next states: see reliability/)
    same = ioda.History(h.states.copy(), h.episode_ids.copy())
    moved = ioda.History(h.states + np.eye(1, 2) * 1e-12 * (np.arange(200) == 7)[:, None],
                         h.episode_ids)
    relabelled = ioda.History(h.states, np.where(np.arange(200) == 150, 7, h.episode_ids))
    reshaped = ioda.History(h.states.reshape(100, 4), np.repeat(np.arange(2), 50))
    prints = {fingerprint(x) for x in (moved, relabelled, reshaped)}
    assert fingerprint(h) == fingerprint(same) and fingerprint(h) not in prints and len(prints) == 3


def test_the_fingerprint_covers_the_shape_where_bytes_alone_collide():
    """Mutation: leaving the shape out. (200, 2) states and (300, 1) states whose episode ids
    carry the rest of the first history's bytes hash the same stream without it."""
    h = trajectories(200, 2, seed=0)
    flat = h.states.ravel()
    ids = np.concatenate([flat[300:].view(np.int64), h.episode_ids])
    twin = ioda.History(flat[:300].reshape(300, 1), ids)
    stream = np.concatenate([twin.states.ravel(), twin.episode_ids.view(np.float64)])
    assert stream.tobytes() == h.states.tobytes() + h.episode_ids.tobytes()
    assert fingerprint(twin) != fingerprint(h)


def test_the_key_does_not_depend_on_parameter_order_and_takes_numpy_values():
    """Mutations: `sort_keys=True` and `default=str` dropped."""
    assert artefact_key("metric", "l1", {"a": 1, "b": 2}) == artefact_key("metric", "l1", {"b": 2, "a": 1})
    key = artefact_key("search", "faiss", {"m": np.int64(32), "path": Path("x")}, "h")
    assert key != artefact_key("search", "faiss", {"m": np.int64(16), "path": Path("x")}, "h")


def test_key_params_leave_out_only_the_cosmetic_ones():
    det = ioda.create("detector", "deep_svdd", epochs=3, progress=True)
    params = key_params(det)
    assert "progress" not in params and params["epochs"] == 3
    assert set(params) == set(det.get_params(deep=False)) - {"progress"}
    assert key_params(ioda.create("search", "faiss")) == ioda.create("search", "faiss").get_params()


# -- the entries: get_or_fit ---------------------------------------------------------------


def test_the_cache_path_names_kind_plugin_and_key(tmp_path):
    cache = ArtefactCache(tmp_path)
    key = "ab" * 32
    assert cache.path("search", "faiss", key) == tmp_path / "search" / f"faiss-{key[:24]}.npz"
    assert cache.root == tmp_path


def test_an_uncacheable_plugin_is_fitted_every_time_and_never_written(tmp_path):
    cache = ArtefactCache(tmp_path)
    det = ioda.create("detector", "iforest")
    calls = []
    result, hit = cache.get_or_fit("detector", det, "k" * 64, lambda: calls.append(1) or "fitted",
                                   lambda p: "loaded")
    assert (result, hit, calls) == ("fitted", False, [1]) and not any(tmp_path.iterdir())


def test_an_entry_another_job_evicted_first_is_refitted(tmp_path, caplog):
    """Mutation: `unlink(missing_ok=True)` as False: two jobs meeting one bad entry."""
    cache = ArtefactCache(tmp_path)
    det = ioda.create("detector", "deep_svdd", epochs=1)
    path = cache.path("detector", det.name, "e" * 64)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"truncated")
    history = trajectories(200, 2, seed=0)

    def load_after_another_job_removed_it(p):
        p.unlink()
        raise ioda.IODAError(f"{p.name} is not a readable Deep SVDD file")

    with caplog.at_level(logging.WARNING, logger="ioda.cache"):
        fitted, hit = cache.get_or_fit("detector", det, "e" * 64, lambda: det.fit(history.states),
                                       load_after_another_job_removed_it)
    assert not hit and path.is_file() and fitted.threshold_ > 0
    assert caplog.messages == [f"cache entry {path} refused, refitting it: {path.name} is not a "
                               "readable Deep SVDD file"]


def test_a_hit_is_loaded_from_the_entry_and_a_miss_is_saved_there(tmp_path, caplog):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    det = ioda.create("detector", "deep_svdd", epochs=1)
    key = artefact_key("detector", det.name, key_params(det), fingerprint(history))
    loaded = []
    with caplog.at_level(logging.INFO, logger="ioda.cache"):
        fitted, hit = cache.get_or_fit("detector", det, key, lambda: det.fit(history.states),
                                       lambda p: loaded.append(p) or type(det).load(p))
    path = cache.path("detector", det.name, key)
    assert not hit and path.is_file() and loaded == []
    assert caplog.messages == [f"cache write: detector deep_svdd ({path.name})"]
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="ioda.cache"):
        again, hit = cache.get_or_fit("detector", det, key, lambda: pytest.fail("refitted a hit"),
                                      lambda p: loaded.append(p) or type(det).load(p))
    assert hit and loaded == [path] and again is not fitted
    assert caplog.messages == [f"cache hit: detector deep_svdd ({path.name})"]
    np.testing.assert_array_equal(again.score(history.states[:9]), fitted.score(history.states[:9]))


# -- ioda.build through the cache ----------------------------------------------------------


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


def test_a_search_fitted_under_one_metric_is_not_served_for_another(tmp_path):
    """Mutation: a cache key for the search that ignores the metric."""
    history = trajectories(600, 3, seed=5)
    cache = ioda.core.cache.ArtefactCache(tmp_path)
    l1 = ioda.build(history, "deep_svdd", "l1", "faiss", cache=cache,
                    detector_params={"epochs": 1})
    l2 = ioda.build(history, "deep_svdd", "l2", "faiss", cache=cache,
                    detector_params={"epochs": 1})
    assert "search" not in l2.cache_hits
    q = far_states(history, 30, seed=2)
    fresh = ioda.build(history, "deep_svdd", "l2", "faiss", detector_params={"epochs": 1})
    np.testing.assert_allclose(l2.search.query(q)[0], fresh.search.query(q)[0], rtol=1e-6)
    assert not np.allclose(l1.search.query(q)[0], l2.search.query(q)[0])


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
