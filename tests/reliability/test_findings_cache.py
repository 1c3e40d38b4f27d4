"""Issue 24's findings about the artefact cache: its key covers every input, and a cache
that cannot be written runs the job uncached. Each test failed on the code before."""

import logging

import numpy as np

import ioda
from ioda.core.cache import ArtefactCache, fingerprint, key_params
from ioda.core.synthetic import trajectories


def _with(h, **arrays):
    fields = {"states": h.states, "episode_ids": h.episode_ids, "next_states": h.next_states,
              "actions": h.actions}
    return ioda.History(**{**fields, **arrays})


def test_the_fingerprint_covers_actions_and_next_states():
    """The learned metric trains on the actions: same states, other actions hit a stale entry."""
    h = trajectories(200, 2, seed=0)
    acted = _with(h, actions=np.zeros((200, 1)))
    other = _with(h, actions=np.ones((200, 1)))
    moved = _with(h, next_states=h.states + 1.0)
    prints = {fingerprint(x) for x in (h, acted, other, moved)}
    assert len(prints) == 4
    assert fingerprint(acted) == fingerprint(_with(h, actions=np.zeros((200, 1))))


def test_the_learned_metric_with_other_actions_misses_the_cache(tmp_path):
    h = trajectories(120, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    params = {"epochs": 1, "hidden_dims": [8], "embed_dim": 4}
    first = ioda.build(_with(h, actions=np.zeros((120, 1))), "knn", "learned", "kdtree",
                       metric_params=params, cache=cache)
    second = ioda.build(_with(h, actions=np.random.default_rng(0).normal(size=(120, 1))), "knn",
                        "learned", "kdtree", metric_params=params, cache=cache)
    assert first.cache_hits == [] and second.cache_hits == []


def test_weights_rewritten_in_the_same_file_are_read_again(tmp_path):
    """``metric.weights=PATH`` was keyed by the path string: retrained weights were never read."""
    h = trajectories(300, 2, seed=0)
    weights = tmp_path / "phi.npz"
    ioda.create("metric", "learned", epochs=1, seed=0).fit_history(h).save(weights)
    cache = ArtefactCache(tmp_path / "cache")
    first = ioda.build(h, "knn", "learned", "kdtree", metric_params={"weights": str(weights)},
                       cache=cache)
    key_before = key_params(first.metric)
    ioda.create("metric", "learned", epochs=1, seed=1).fit_history(h).save(weights)
    second = ioda.build(h, "knn", "learned", "kdtree", metric_params={"weights": str(weights)},
                        cache=cache)
    assert key_params(second.metric) != key_before and second.cache_hits == []
    retrained = type(second.metric).load(weights)
    np.testing.assert_allclose(second.metric.embed(h.states[:5]), retrained.embed(h.states[:5]))


def test_a_cache_that_cannot_be_written_runs_uncached_with_a_warning(tmp_path, caplog):
    h = trajectories(200, 2, seed=0)
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("a file where the cache folder should be")  # mkdir under it fails
    with caplog.at_level(logging.WARNING, logger="ioda.cache"):
        step = ioda.build(h, "deep_svdd", "l1", "kdtree", detector_params={"epochs": 1},
                          cache=ArtefactCache(blocked))
    assert step.cache_hits == [] and step.detector.threshold_ > 0
    assert any("cannot be written" in m and "runs uncached" in m for m in caplog.messages)


def test_a_full_cache_runs_uncached_with_a_warning(tmp_path, caplog, monkeypatch):
    from ioda.core import files

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    h = trajectories(200, 2, seed=0)
    monkeypatch.setattr(files.tempfile, "mkstemp", full)
    with caplog.at_level(logging.WARNING, logger="ioda.cache"):
        step = ioda.build(h, "deep_svdd", "l1", "kdtree", detector_params={"epochs": 1},
                          cache=ArtefactCache(tmp_path))
    assert step.detector.threshold_ > 0
    assert any("No space left on device" in m for m in caplog.messages)
