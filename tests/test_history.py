"""History: validation and file formats (never pickle)."""

import numpy as np
import pytest

from ioda import History, IODAError
from ioda.core.synthetic import trajectories


def test_npz_roundtrip_keeps_every_field(tmp_path):
    h = trajectories(120, 3, steps=40)
    h = History(h.states, h.episode_ids, h.next_states, actions=np.ones((120, 2)))
    loaded = History.load(h.save(tmp_path / "d.npz"))
    for field in ("states", "episode_ids", "next_states", "actions"):
        np.testing.assert_array_equal(getattr(loaded, field), getattr(h, field))
    assert loaded.n_episodes == 3


def test_npy_and_csv_read_states_like_the_reference_code(tmp_path):
    states = np.arange(12.0).reshape(4, 3)
    np.save(tmp_path / "d.npy", states)
    np.savetxt(tmp_path / "d.csv", states, delimiter=",")
    np.testing.assert_array_equal(History.load(tmp_path / "d.npy").states, states)
    np.testing.assert_array_equal(History.load(tmp_path / "d.csv").states, states)


def test_save_refuses_other_suffix(tmp_path):
    with pytest.raises(IODAError, match="saved as .npz"):
        History(np.zeros((2, 2))).save(tmp_path / "d.pkl")


def test_pickled_arrays_are_refused(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, states=np.array([{"a": 1}], dtype=object))
    with pytest.raises(IODAError, match="not a readable history"):
        History.load(path)


def test_npz_without_states_is_not_a_history(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, weights=np.zeros(3))
    with pytest.raises(IODAError, match=r"not a history.*\['weights'\]"):
        History.load(path)


def test_truncated_file_is_refused(tmp_path):
    path = History(np.zeros((50, 2))).save(tmp_path / "d.npz")
    path.write_bytes(path.read_bytes()[:40])
    with pytest.raises(IODAError, match="not a readable history"):
        History.load(path)


def test_missing_file_and_unknown_suffix(tmp_path):
    with pytest.raises(IODAError, match="no history file"):
        History.load(tmp_path / "absent.npz")
    (tmp_path / "d.txt").write_text("1,2")
    with pytest.raises(IODAError, match=r"must be .npz, .npy or .csv"):
        History.load(tmp_path / "d.txt")


@pytest.mark.parametrize(
    ("states", "message"),
    [
        (np.zeros((0, 3)), "at least 1 row"),
        (np.array([[0.0, np.nan]]), "must be finite; row 0 column 1 is nan"),
        (np.zeros((2, 2, 2)), r"shape \(n, d\)"),
        (np.array([["a", "b"]]), "must be numeric"),
    ],
)
def test_bad_states_are_refused(states, message):
    with pytest.raises(IODAError, match=message):
        History(states)


def test_mismatched_fields_are_refused():
    with pytest.raises(IODAError, match=r"episode_ids must be an integer array of shape \(3,\)"):
        History(np.zeros((3, 2)), episode_ids=np.zeros(2, dtype=int))
    with pytest.raises(IODAError, match="next_states have dimension 3, expected 2"):
        History(np.zeros((3, 2)), next_states=np.zeros((3, 3)))


def test_first_episodes_keeps_whole_episodes_in_order():
    h = History(np.arange(12.0).reshape(6, 2), episode_ids=np.array([7, 7, 3, 3, 3, 9]))
    first = h.first_episodes(2)
    np.testing.assert_array_equal(first.episode_ids, [7, 7, 3, 3, 3])
    np.testing.assert_array_equal(first.states, h.states[:5])
