"""The lander's policies on disk: the SAC actor's weights alone, in a plain ``.npz``.

A stable-baselines3 ``.zip`` holds the critics, the optimiser and pickled objects; the
lander ships none of that. [save_actor][ioda.tasks.lander.policy.save_actor] writes the
deterministic actor (hidden layers, mean layer, action bounds, activation) as numeric and
string arrays; [load_actor][ioda.tasks.lander.policy.load_actor] reads them with
``np.load(allow_pickle=False)`` into a numpy [SACActor][ioda.core.sac_actor.SACActor], so
loading a policy never runs code from the file.

[MainEngine][ioda.tasks.lander.policy.MainEngine] turns the actor (which drives the
main engine only, as it was trained) into the task's ``obs -> full action`` policy.
"""

from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, read_npz
from ioda.core.sac_actor import SACActor


def actor_arrays_from_zip(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The actor's arrays of an SB3 SAC zip, read with ``torch.load(weights_only=True)``.

    For a zip this project's training just wrote; the pickled parts are never read.
    """
    import torch

    with zipfile.ZipFile(path) as zf:
        state = torch.load(io.BytesIO(zf.read("policy.pth")), weights_only=True, map_location="cpu")
    arrays: dict[str, np.ndarray] = {}
    i = 0
    while f"actor.latent_pi.{2 * i}.weight" in state:
        for part in ("weight", "bias"):
            arrays[f"hidden{i}_{part}"] = state[f"actor.latent_pi.{2 * i}.{part}"].numpy()
        i += 1
    arrays["mu_weight"] = state["actor.mu.weight"].numpy()
    arrays["mu_bias"] = state["actor.mu.bias"].numpy()
    return arrays


def save_actor(arrays: dict[str, np.ndarray], path: str | os.PathLike, action_low,
               action_high, activation: str = "ReLU") -> Path:
    """Write the actor ``arrays`` (of `actor_arrays_from_zip`) and its bounds to ``path``."""
    path = Path(path)
    if path.suffix != ".npz":
        raise IODAError(f"actor files are .npz, got {path.name!r}")
    out = {k: np.asarray(v, dtype=np.float32) for k, v in arrays.items()}
    out["action_low"] = np.asarray(action_low, dtype=np.float32).reshape(-1)
    out["action_high"] = np.asarray(action_high, dtype=np.float32).reshape(-1)
    out["activation"] = np.array(activation)
    load_from(out, path.name)  # refuse to write what would not load
    return atomic_write(path, lambda f: np.savez_compressed(f, **out))


def load_actor(path: str | os.PathLike) -> SACActor:
    """The deterministic SAC actor of an actor ``.npz`` (never unpickles)."""
    return load_from(read_npz(path, "actor"), Path(path).name)


def load_from(arrays: dict[str, np.ndarray], name: str) -> SACActor:
    """An [SACActor][ioda.core.sac_actor.SACActor] from the arrays of an actor file."""
    needed = {"mu_weight", "mu_bias", "action_low", "action_high", "activation"}
    missing = sorted(needed - arrays.keys())
    if missing:
        raise IODAError(f"{name} is not an actor file: it lacks {missing}")
    hidden, i = [], 0
    while f"hidden{i}_weight" in arrays:
        if f"hidden{i}_bias" not in arrays:
            raise IODAError(f"{name}: hidden{i}_weight has no hidden{i}_bias")
        hidden.append((arrays[f"hidden{i}_weight"], arrays[f"hidden{i}_bias"]))
        i += 1
    activation = arrays["activation"]
    if activation.dtype.kind != "U" or activation.shape != ():
        raise IODAError(f"{name}: activation must be one string, got {activation.dtype} "
                        f"{activation.shape}")
    return SACActor(hidden, (arrays["mu_weight"], arrays["mu_bias"]), arrays["action_low"],
                    arrays["action_high"], activation=str(activation), name=name)


class MainEngine:
    """``obs -> [main engine, 0]``: the actor drives axis 0; axis 1 is the user's.

    Takes ``(8,)`` or ``(n, 8)`` observations, as the actor does.

    Example:
        >>> actor = SACActor([], (np.zeros((1, 8)), np.zeros(1)), [-1], [1])
        >>> MainEngine(actor)(np.zeros(8)).tolist()
        [0.0, 0.0]
    """

    def __init__(self, actor: SACActor):
        if actor.action_dim != 1:
            raise IODAError(f"{actor.name} drives {actor.action_dim} axes; a lander policy "
                            "drives the main engine alone (1)")
        self.actor = actor

    def __call__(self, obs) -> np.ndarray:
        main = self.actor(obs)
        return np.concatenate([main, np.zeros_like(main)], axis=-1)
