"""The history D: the states a user has watched, grouped into episodes."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, check_npy, read_npz
from ioda.core.validation import as_states, check_int

_FIELDS = ("states", "episode_ids", "next_states", "actions")


def _frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only copy of ``arr``."""
    out = np.array(arr, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class History:
    """States ``(n, d)`` with the episode each came from, and optionally what followed.

    Args:
        states: the visited states, row ``i`` at step ``i`` of its episode.
        episode_ids: ``(n,)`` integer episode of each row (all zeros when unknown).
        next_states: ``(n, d)`` successor of each state, when recorded.
        actions: ``(n, a)`` action taken in each state, when recorded.

    Example:
        >>> h = History(np.zeros((3, 2)))
        >>> len(h), h.dim
        (3, 2)
    """

    states: np.ndarray
    episode_ids: np.ndarray | None = None
    next_states: np.ndarray | None = None
    actions: np.ndarray | None = None

    def __post_init__(self):
        # Every array is copied and frozen: changing the caller's array after ioda.build
        # cannot desynchronise an index from the history it was built on.
        states = _frozen(as_states(self.states, name="history states", min_rows=1))
        n = len(states)
        ids = np.zeros(n, dtype=np.int64) if self.episode_ids is None else np.asarray(self.episode_ids)
        if ids.shape != (n,) or ids.dtype.kind not in "iu":
            raise IODAError(
                f"episode_ids must be an integer array of shape ({n},), "
                f"got dtype {ids.dtype} shape {ids.shape}"
            )
        if ids.dtype.kind == "u" and n and ids.max() > np.iinfo(np.int64).max:
            raise IODAError(f"episode_ids must fit in int64; the largest is {ids.max()}")
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "episode_ids", _frozen(ids.astype(np.int64)))
        if self.next_states is not None:
            nxt = as_states(self.next_states, states.shape[1], name="next_states")
            if len(nxt) != n:
                raise IODAError(f"next_states must have {n} rows like states, got {len(nxt)}")
            object.__setattr__(self, "next_states", _frozen(nxt))
        if self.actions is not None:
            act = as_states(self.actions, name="actions")
            if len(act) != n:
                raise IODAError(f"actions must have {n} rows like states, got {len(act)}")
            object.__setattr__(self, "actions", _frozen(act))

    def __len__(self) -> int:
        return len(self.states)

    @property
    def dim(self) -> int:
        """The state dimension d."""
        return self.states.shape[1]

    @property
    def n_episodes(self) -> int:
        """How many distinct episodes the history holds."""
        return len(np.unique(self.episode_ids))

    def episode_rows(self, episode: int) -> np.ndarray:
        """Row indices of ``episode``, in order; an error naming the episodes there are."""
        rows = np.flatnonzero(self.episode_ids == episode)
        if not len(rows):
            ids = np.unique(self.episode_ids)
            raise IODAError(f"episode {episode!r} is not in D: its episodes are "
                            f"{ids.min()}..{ids.max()} ({len(ids)} in all)")
        return rows

    def first_episodes(self, n: int) -> History:
        """The rows of the first ``n`` distinct episodes (in order of appearance)."""
        check_int("n (a positive number of episodes)", n, low=1, owner="History.first_episodes")
        _, first = np.unique(self.episode_ids, return_index=True)
        keep = np.isin(self.episode_ids, self.episode_ids[np.sort(first)[:n]])
        return History(*(None if a is None else a[keep] for a in
                         (self.states, self.episode_ids, self.next_states, self.actions)))

    def extended(self, other) -> History:
        """A new history: this one's rows, then `other`'s episodes under fresh episode ids.

        `other` is a [History][ioda.core.history.History] or what `History` accepts (an
        `(n, d)` array of states: one episode). Its episodes keep their grouping and
        order, renumbered after this history's largest id. Both must record the same
        optional fields (`next_states`, `actions`) and have the same state dimension.

        Example:
            >>> D = History(np.zeros((3, 2)), episode_ids=np.array([4, 4, 7]))
            >>> D.extended(np.ones((2, 2))).episode_ids.tolist()
            [4, 4, 7, 8, 8]
        """
        other = other if isinstance(other, History) else History(other)
        return concatenated([self, renumbered(other, int(self.episode_ids.max()) + 1, self)])

    def save(self, path: str | os.PathLike) -> Path:
        """Write the history to a ``.npz`` file, whole or not at all."""
        path = Path(path)
        if path.suffix != ".npz":
            raise IODAError(f"history files are saved as .npz, got {path.name!r}")
        arrays = {f: getattr(self, f) for f in _FIELDS if getattr(self, f) is not None}
        return atomic_write(path, lambda f: np.savez_compressed(f, **arrays))

    @classmethod
    def from_minari(cls, dataset, observation_key: str | None = None) -> History:
        """A history of every episode of a local Minari dataset (or a `minari.MinariDataset`).

        See [ioda.core.minari_io.from_minari][]; nothing is downloaded.
        """
        from ioda.core.minari_io import from_minari  # minari is imported only when used

        return from_minari(dataset, observation_key=observation_key, cls=cls)

    def to_minari(self, dataset_id: str, env=None, **kwargs):
        """Write the history as a new local Minari dataset; returns the `minari.MinariDataset`.

        See [ioda.core.minari_io.to_minari][] for ``env``, rewards, spaces and metadata.
        """
        from ioda.core.minari_io import to_minari

        return to_minari(self, dataset_id, env, **kwargs)

    @classmethod
    def load(cls, path: str | os.PathLike) -> History:
        """Read a history from ``.npz`` (as saved), ``.npy`` or ``.csv`` (states only).

        Never unpickles: object arrays in the file are refused.
        """
        path = Path(path)
        if path.suffix == ".npz":
            data = read_npz(path, "history")
            if "states" not in data:
                raise IODAError(
                    f"{path.name} is not a history: it has arrays {sorted(data)}, expected "
                    "'states' (and optionally 'episode_ids', 'next_states', 'actions')"
                )
            return cls(**{f: data[f] for f in _FIELDS if f in data})
        if path.suffix not in (".npy", ".csv"):
            raise IODAError(f"history files must be .npz, .npy or .csv, got {path.name!r}")
        if not path.is_file():
            raise IODAError(f"no history file at {str(path)!r}")
        try:
            if path.suffix == ".npy":
                check_npy(path)  # before np.load allocates what the header declares
                return cls(np.load(path, allow_pickle=False))
            return cls(np.loadtxt(path, delimiter=",", ndmin=2))
        except (ValueError, OSError, EOFError) as exc:
            raise IODAError(f"{path.name} is not a readable history file: {exc}") from exc


def renumbered(other: History, start: int, like: History) -> History:
    """`other` with its episodes numbered `start, start + 1, ...` (by id), checked to extend `like`.

    Raises:
        IODAError: when `other`'s state dimension or recorded fields differ from `like`'s,
            naming both.
    """
    if other.dim != like.dim:
        raise IODAError(f"the new states have dimension {other.dim}, the history's have "
                        f"{like.dim}: only states of dimension {like.dim} can extend it")
    for field in ("next_states", "actions"):
        has, gets = getattr(like, field) is not None, getattr(other, field) is not None
        if has != gets:
            raise IODAError(f"the history {'records' if has else 'does not record'} {field} "
                            f"but the new episodes {'do not' if has else 'do'}: both or neither")
    if like.actions is not None and like.actions.shape[1] != other.actions.shape[1]:
        raise IODAError(f"the new actions have {other.actions.shape[1]} columns, the history's "
                        f"have {like.actions.shape[1]}")
    _, rank = np.unique(other.episode_ids, return_inverse=True)
    if start + int(rank.max(initial=0)) > np.iinfo(np.int64).max:
        raise IODAError(f"episode ids overflow int64 after {start}")
    ids = start + rank.astype(np.int64)
    return History(other.states, ids, other.next_states, other.actions)


def concatenated(parts: list[History]) -> History:
    """The rows of `parts`, in order, episode ids kept (they are assumed disjoint)."""
    if len(parts) == 1:
        return parts[0]
    fields = [None if getattr(parts[0], f) is None else np.concatenate([getattr(p, f) for p in parts])
              for f in _FIELDS]
    return History(*fields)
