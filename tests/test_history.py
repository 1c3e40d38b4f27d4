"""History: validation, a frozen copy of the caller's states, and file formats (never pickle)."""

import numpy as np
import pytest

import ioda
from ioda import History, IODAError
from ioda.core.synthetic import trajectories

# -- files ---------------------------------------------------------------------------------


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


def test_a_bit_flipped_npz_and_a_directory_target_give_clear_errors(tmp_path):
    history = ioda.History(np.random.default_rng(0).normal(size=(200, 3)))
    path = history.save(tmp_path / "h.npz")
    data = bytearray(path.read_bytes())
    for i in range(100, len(data), 97):
        data[i] ^= 0xFF
    (tmp_path / "bad.npz").write_bytes(bytes(data))
    with pytest.raises(ioda.IODAError, match="bad.npz is not a readable history file"):
        ioda.History.load(tmp_path / "bad.npz")
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(ioda.IODAError, match="it is a directory"):
        history.save(tmp_path / "dir.npz")


# -- what a history accepts ----------------------------------------------------------------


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


def test_refusals_of_a_bad_history_name_the_cause():
    """Mutations: the messages for next_states of the wrong length and for a history that
    is not an ioda.History replaced (by None, by the type of None)."""
    with pytest.raises(ioda.IODAError, match=r"^next_states must have 3 rows like states, got 2$"):
        ioda.History(np.zeros((3, 2)), next_states=np.zeros((2, 2)))
    with pytest.raises(ioda.IODAError, match=r"must be an ioda\.History, got ndarray$"):
        ioda.UserExpectation(np.zeros((3, 2)), lambda w, s, u: w)


def test_episode_ids_beyond_int64_and_a_negative_episode_count_are_refused():
    with pytest.raises(ioda.IODAError, match="fit in int64"):
        ioda.History(np.zeros((2, 2)), np.array([0, 2**63], dtype=np.uint64))
    history = ioda.History(np.zeros((4, 2)), np.array([0, 0, 1, 2]))
    for n in (-1, 0, True, 1.5):
        with pytest.raises(ioda.IODAError, match="positive number of episodes"):
            history.first_episodes(n)
    assert history.first_episodes(2).n_episodes == 2


def test_unsigned_episode_ids_that_fit_are_accepted():
    """Mutation: `kind == "u" and n and max > int64 max` as `kind == "u" or ...` (every
    unsigned id array refused)."""
    history = ioda.History(np.zeros((3, 2)), episode_ids=np.array([0, 0, 7], dtype=np.uint64))
    assert history.episode_ids.dtype == np.int64 and history.episode_ids.tolist() == [0, 0, 7]
    with pytest.raises(ioda.IODAError, match="must fit in int64"):
        ioda.History(np.zeros((1, 2)), episode_ids=np.array([2**63], dtype=np.uint64))


# -- episodes ------------------------------------------------------------------------------


def test_first_episodes_keeps_whole_episodes_in_order():
    h = History(np.arange(12.0).reshape(6, 2), episode_ids=np.array([7, 7, 3, 3, 3, 9]))
    first = h.first_episodes(2)
    np.testing.assert_array_equal(first.episode_ids, [7, 7, 3, 3, 3])
    np.testing.assert_array_equal(first.states, h.states[:5])


# -- a frozen history ----------------------------------------------------------------------


def test_changing_the_callers_array_after_build_changes_nothing():
    states = trajectories(500, 2, seed=3).states.copy()
    history = ioda.History(states)
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree")
    states[:] = 1000.0  # the caller's array, after build
    imagined, ood, info = step.imagine(np.array([5.0, 5.0]))
    assert ood[0] and np.abs(imagined[0]).max() < 100
    np.testing.assert_array_equal(imagined[0], history.states[info["index"][0]])
    with pytest.raises(ValueError, match="read-only"):
        history.states[0, 0] = 1.0
