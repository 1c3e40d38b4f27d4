"""A [ioda.History][] to and from a local [Minari](https://minari.farama.org) dataset.

Minari stores each episode as ``T + 1`` observations and ``T`` actions. In a history, step
``t`` of an episode is the row ``(observations[t], actions[t], observations[t + 1])``, so
``observations[:-1]`` are the states, ``observations[1:]`` the next states. Minari is
imported only when these functions run (``pip install "minari[hdf5]"``); nothing is
downloaded.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.history import History


def _minari():
    try:
        import minari
    except ImportError as exc:
        raise IODAError('Minari datasets need the minari package: pip install "minari[hdf5]>=0.5.4"') from exc
    return minari


METADATA_LIMIT = 16 * 2**20
"""The largest ``data/metadata.json`` read (bytes): a dataset's metadata is a few KiB."""


def check_metadata(data_path: str | Path) -> dict[str, Any]:
    """Read a local dataset's ``metadata.json`` (bounded) and refuse one that would run code.

    Minari's reader builds the spaces it lacks by calling ``gym.make(env_spec)``, which
    imports and calls the spec's ``entry_point``: any function named in the file. A
    dataset must therefore record both spaces itself; one that does not is refused here,
    before Minari reads it.

    Raises:
        IODAError: the file is missing, too large, not a JSON mapping, or lacks
            ``observation_space`` or ``action_space``.
    """
    path = Path(data_path) / "metadata.json"
    try:
        with open(path, "rb") as f:
            raw = f.read(METADATA_LIMIT + 1)
    except OSError as exc:
        raise IODAError(f"cannot read the Minari metadata {str(path)!r}: {exc}") from exc
    if len(raw) > METADATA_LIMIT:
        raise IODAError(f"the Minari metadata {str(path)!r} is over {METADATA_LIMIT} bytes; refused")
    try:
        metadata = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise IODAError(f"the Minari metadata {str(path)!r} is not JSON: {exc}") from exc
    if not isinstance(metadata, dict):
        raise IODAError(f"the Minari metadata {str(path)!r} must be a JSON object, got "
                        f"{type(metadata).__name__}")
    missing = [k for k in ("observation_space", "action_space") if not isinstance(metadata.get(k), str)]
    if missing:
        raise IODAError(
            f"the Minari dataset at {str(path.parent.parent)!r} does not record its "
            f"{' and '.join(missing)} in data/metadata.json; Minari would make its environment "
            f"from env_spec ({str(metadata.get('env_spec'))[:120]!r}) to get them, which imports "
            "and runs the spec's entry point. Refused: record both spaces in the dataset "
            "(to_minari always does), or load it with minari yourself if you trust its source")
    return metadata


def _local_dataset(minari, dataset_id: str):
    from minari.storage.datasets_root_dir import get_dataset_path

    data_path = get_dataset_path(dataset_id) / "data"
    if data_path.is_dir():
        check_metadata(data_path)  # before Minari reads it: no gym.make of its env_spec
    try:
        return minari.load_dataset(dataset_id, download=False)
    except FileNotFoundError as exc:
        raise IODAError(
            f"no local Minari dataset {dataset_id!r} under {str(get_dataset_path())!r} "
            "(MINARI_DATASETS_PATH); list the local ones with `minari list local` or "
            "minari.list_local_datasets(), and download with `minari download ID` beforehand"
        ) from exc
    except ValueError as exc:  # an unsupported dataset version, a malformed id
        raise IODAError(f"cannot open the Minari dataset {dataset_id!r}: {exc}") from exc


def _flat(values: Any, what: str, key: str | None, steps: int, episode: int) -> np.ndarray:
    if isinstance(values, dict):
        if key is None:
            raise IODAError(f"episode {episode} has dict {what} with keys {sorted(values)}; "
                            "pick one with observation_key=")
        if key not in values:
            raise IODAError(f"observation_key {key!r} is not among the {what} keys {sorted(values)}")
        values = values[key]
    if not isinstance(values, np.ndarray):
        raise IODAError(f"episode {episode}: only flat Box {what} are supported, got {type(values).__name__}")
    if values.ndim == 1 and what == "actions":
        values = values[:, None]  # Discrete or scalar actions: one column
    if values.ndim != 2 or len(values) != steps:
        raise IODAError(f"episode {episode}: {what} must have shape ({steps}, d) (a flat Box), "
                        f"got {values.shape}")
    return values


def from_minari(dataset, observation_key: str | None = None, *, cls: type[History] = History) -> History:
    """Read every episode of a Minari dataset into a history.

    Args:
        dataset: a `minari.MinariDataset`, or the id of a dataset already on this machine.
        observation_key: for Dict observations, the key of the flat Box to use as states.
        cls: the class to build (a subclass of [ioda.History][]).

    Returns:
        States ``observations[:-1]``, next states ``observations[1:]``, the actions, and
        each row's Minari episode id.

    Raises:
        IODAError: the id is not local, its metadata lacks a space (Minari would run the
            env spec's code to make it: [check_metadata][ioda.core.minari_io.check_metadata]),
            the observations are not a flat Box (or a Dict without ``observation_key``),
            or the dataset has no steps.
    """
    minari = _minari()
    if isinstance(dataset, str):
        dataset = _local_dataset(minari, dataset)
    elif not isinstance(dataset, minari.MinariDataset):
        raise IODAError(f"from_minari takes a minari.MinariDataset or a local dataset id, "
                        f"got {type(dataset).__name__}")
    parts: dict[str, list[np.ndarray]] = {"states": [], "next": [], "actions": [], "ids": []}
    for episode in dataset.iterate_episodes():
        steps = len(episode)
        obs = _flat(episode.observations, "observations", observation_key, steps + 1, episode.id)
        parts["states"].append(obs[:-1])
        parts["next"].append(obs[1:])
        parts["actions"].append(_flat(episode.actions, "actions", None, steps, episode.id))
        parts["ids"].append(np.full(steps, episode.id, dtype=np.int64))
    if not sum(map(len, parts["ids"])):
        raise IODAError(f"Minari dataset {dataset.id!r} has no steps to make a history of")
    states, nxt, actions, ids = (np.concatenate(parts[k]) for k in ("states", "next", "actions", "ids"))
    return cls(states, ids, nxt, actions)


def _box(space, dim: int, what: str):
    import gymnasium as gym

    if space is None:
        return gym.spaces.Box(-np.inf, np.inf, (dim,), np.float64)
    if not isinstance(space, gym.spaces.Box) or space.shape != (dim,):
        raise IODAError(f"the {what} space must be a Box of shape ({dim},) like the history, got {space}")
    return space


def _per_row(values, n: int, what: str, dtype) -> np.ndarray:
    arr = np.zeros(n, dtype=dtype) if values is None else np.asarray(values)
    if arr.shape != (n,):
        raise IODAError(f"{what} must have shape ({n},), one per history row, got {arr.shape}")
    return arr.astype(dtype)


def _episode_buffers(history: History, rewards, terminations, obs_dtype, act_dtype) -> list:
    """One Minari `EpisodeBuffer` per episode id, in order of first appearance."""
    from minari.data_collector import EpisodeBuffer

    _, first = np.unique(history.episode_ids, return_index=True)
    buffers = []
    for number, episode in enumerate(history.episode_ids[np.sort(first)]):
        rows = np.flatnonzero(history.episode_ids == episode)
        states, nxt = history.states[rows], history.next_states[rows]
        broken = np.flatnonzero((nxt[:-1] != states[1:]).any(axis=1))
        if len(broken):
            raise IODAError(f"episode {episode} is not one chain: next_states of row {rows[broken[0]]} "
                            f"differs from the state of row {rows[broken[0] + 1]}; Minari stores an "
                            "episode as one sequence of observations")
        if terminations[rows[:-1]].any():
            raise IODAError(f"episode {episode} terminates at row {rows[np.argmax(terminations[rows])]}, "
                            "before its last row; terminations may be true only on an episode's last row")
        truncations = np.zeros(len(rows), dtype=bool)
        truncations[-1] = not terminations[rows[-1]]
        buffers.append(EpisodeBuffer(
            id=number, observations=np.vstack([states, nxt[-1:]]).astype(obs_dtype),
            actions=history.actions[rows].astype(act_dtype), rewards=rewards[rows],
            terminations=terminations[rows], truncations=truncations))
    return buffers


def to_minari(history: History, dataset_id: str, env=None, *, rewards=None, terminations=None,
              observation_space=None, action_space=None, **metadata):
    """Write a history as a new local Minari dataset, one Minari episode per episode id.

    Episodes are written in order of first appearance and renumbered ``0, 1, ...``. Each
    episode's observations are its states followed by its last next state, so within an
    episode ``next_states[t]`` must equal ``states[t + 1]``.

    Args:
        history: a history with ``next_states`` and ``actions``.
        dataset_id: the new dataset's id, e.g. ``"ioda/nav2d/return-v0"``.
        env: the environment the history came from (id, `gymnasium.Env` or `EnvSpec`),
            recorded so the dataset can recover it; its spaces are used unless given.
        rewards: ``(n,)`` reward of each row (zeros by default; a history has none).
        terminations: ``(n,)`` whether each row ended its episode by termination; a last
            step not terminated is marked truncated.
        observation_space: default the env's, else an unbounded float64 Box.
        action_space: default the env's, else an unbounded float64 Box.
        **metadata: passed on to `minari.create_dataset_from_buffers` (``author``,
            ``description``, ``algorithm_name``, ``code_permalink``, ...).

    Returns:
        The new `minari.MinariDataset`.

    Raises:
        IODAError: the history lacks next states or actions, its episodes are not
            chained, the spaces do not fit it, or the dataset id exists already.
    """
    import gymnasium as gym

    minari = _minari()
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage.datasets_root_dir import get_dataset_path

    if history.next_states is None or history.actions is None:
        missing = [f for f in ("next_states", "actions") if getattr(history, f) is None]
        raise IODAError(f"to_minari needs a history with next_states and actions; this one lacks {missing}")
    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError) as exc:
        raise IODAError(f"{dataset_id!r} is not a Minari dataset id; ids look like "
                        "'namespace/name-v0' (the namespace is optional)") from exc
    path = get_dataset_path(dataset_id)
    if path.exists():
        raise IODAError(f"a Minari dataset {dataset_id!r} exists already at {str(path)!r}; pick another "
                        "id or version, or remove it with minari.delete_dataset(id)")
    n = len(history)
    rewards = _per_row(rewards, n, "rewards", np.float64)
    terminations = _per_row(terminations, n, "terminations", bool)
    if env is not None and (observation_space is None or action_space is None):
        try:
            made = env if isinstance(env, gym.Env) else gym.make(env)
        except gym.error.Error as exc:
            raise IODAError(f"cannot make the environment {env!r}: {exc}") from exc
        observation_space = made.observation_space if observation_space is None else observation_space
        action_space = made.action_space if action_space is None else action_space
        if made is not env:
            made.close()
    obs_space = _box(observation_space, history.dim, "observation")
    act_space = _box(action_space, history.actions.shape[1], "action")
    buffers = _episode_buffers(history, rewards, terminations, obs_space.dtype, act_space.dtype)
    try:
        return minari.create_dataset_from_buffers(
            dataset_id, buffers, env=env, observation_space=obs_space, action_space=act_space, **metadata)
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)  # no half-written dataset left behind
        raise
