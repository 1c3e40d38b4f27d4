"""The lander's policies on disk: the SAC actor's weights alone, in a plain ``.npz``.

A stable-baselines3 ``.zip`` holds the critics, the optimiser and pickled objects; the
lander ships none of that: the actor, and the twin critic for the ``value_gate`` monitor,
each in its own ``.npz``. [save_actor][ioda.tasks.lander.policy.save_actor] writes the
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
from ioda.core.sac_critic import SACCritic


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
    hidden = _layers(arrays, "hidden{}_", name)
    return SACActor(hidden, (arrays["mu_weight"], arrays["mu_bias"]), arrays["action_low"],
                    arrays["action_high"], activation=_activation(arrays, name), name=name)


def critic_path_of(actor: str | os.PathLike) -> Path:
    """The critic ``.npz`` written beside the actor ``actor``."""
    actor = Path(actor)
    return actor.with_name(actor.stem + "_critic.npz")


def save_critic(critic: SACCritic, path: str | os.PathLike) -> Path:
    """Write the twin critic of an [SACCritic][ioda.core.sac_critic.SACCritic] to ``path``."""
    path = Path(path)
    out: dict[str, np.ndarray] = {"action_low": critic.low, "action_high": critic.high,
                                  "activation": np.array(critic.activation)}
    for q, net in enumerate(critic.nets):
        for j, (w, b) in enumerate(net):
            out[f"q{q}_layer{j}_weight"] = np.asarray(w, dtype=np.float32).T  # (out, in), as torch
            out[f"q{q}_layer{j}_bias"] = np.asarray(b, dtype=np.float32)
    critic_from(out, path.name)  # refuse to write what would not load
    return atomic_write(path, lambda f: np.savez_compressed(f, **out))


def load_critic(path: str | os.PathLike) -> SACCritic:
    """The twin critic of a critic ``.npz`` (never unpickles)."""
    return critic_from(read_npz(path, "critic"), Path(path).name)


def critic_from(arrays: dict[str, np.ndarray], name: str) -> SACCritic:
    """An [SACCritic][ioda.core.sac_critic.SACCritic] from the arrays of a critic file."""
    missing = sorted({"action_low", "action_high", "activation", "q0_layer0_weight"} - arrays.keys())
    if missing:
        raise IODAError(f"{name} is not a critic file: it lacks {missing}")
    nets, q = [], 0
    while f"q{q}_layer0_weight" in arrays:
        nets.append(_layers(arrays, f"q{q}_layer{{}}_", name))
        q += 1
    return SACCritic(nets, arrays["action_low"], arrays["action_high"], _activation(arrays, name))


def _activation(arrays: dict[str, np.ndarray], name: str) -> str:
    activation = arrays["activation"]
    if activation.dtype.kind != "U" or activation.shape != ():
        raise IODAError(f"{name}: activation must be one string, got {activation.dtype} "
                        f"{activation.shape}")
    return str(activation)


def _layers(arrays: dict[str, np.ndarray], prefix: str, name: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The ``(weight, bias)`` pairs ``prefix.format(i) + "weight"/"bias"``, i = 0, 1, ... while present."""
    layers, i = [], 0
    while (weight := prefix.format(i) + "weight") in arrays:
        bias = prefix.format(i) + "bias"
        if bias not in arrays:
            raise IODAError(f"{name}: {weight} has no {bias}")
        layers.append((arrays[weight], arrays[bias]))
        i += 1
    return layers


class MainEngineCritic:
    """``Q(s, a)`` of the full lander action: the critic values the main engine's axis alone."""

    def __init__(self, critic: SACCritic):
        self.critic = critic

    def __call__(self, obs, actions) -> np.ndarray:
        return self.critic(obs, np.asarray(actions, dtype=np.float32).reshape(len(obs), -1)[:, :1])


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
