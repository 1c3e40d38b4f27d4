"""Read a stable-baselines3 SAC policy zip without running any code from it.

`SAC.load` unpickles (cloudpickle) every ``":serialized:"`` entry of the zip's ``data``
JSON, so a crafted policy file runs arbitrary code. [load_sac_actor][ioda.core.policy_files.load_sac_actor]
reads the same zip with `zipfile`, takes only the plain JSON fields of ``data`` (the pickled
payloads are never decoded), reads ``policy.pth`` with ``torch.load(weights_only=True)``
and rebuilds the deterministic actor as a numpy [SACActor][ioda.core.sac_actor.SACActor].
"""

from __future__ import annotations

import io
import json
import os
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.sac_actor import SACActor

MAX_FILE_BYTES = 1 << 30
"""The largest policy zip read, on disk."""
MAX_MEMBER_BYTES = {"data": 16 << 20, "policy.pth": 512 << 20}
"""The largest uncompressed size read of each zip member (guards against zip bombs)."""

_BOX_TYPES = ("<class 'gymnasium.spaces.box.Box'>", "<class 'gym.spaces.box.Box'>")
_ACTIVATION = re.compile(r"<class 'torch\.nn\.modules\.activation\.(\w+)'>")
_LATENT = re.compile(r"actor\.latent_pi\.(\d+)\.(weight|bias)")
_ACTOR_KEYS = {"actor.mu.weight", "actor.mu.bias", "actor.log_std.weight", "actor.log_std.bias"}


def _read_members(path: Path) -> dict[str, bytes]:
    if not path.is_file():
        raise IODAError(f"no SAC policy file at {str(path)!r}")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise IODAError(f"{path.name} is {size} bytes; policy files over {MAX_FILE_BYTES} are refused")
    try:
        with zipfile.ZipFile(path) as zf:
            infos = {i.filename: i for i in zf.infolist()}
            missing = [m for m in MAX_MEMBER_BYTES if m not in infos]
            if missing:
                held = sorted(infos)
                raise IODAError(f"{path.name} is not a stable-baselines3 policy: it lacks {missing}; "
                                f"it holds {held[:8]}{' and more' if len(held) > 8 else ''}")
            out = {}
            for member, limit in MAX_MEMBER_BYTES.items():
                if infos[member].file_size > limit:
                    raise IODAError(f"{path.name}: {member!r} unpacks to {infos[member].file_size} "
                                    f"bytes; at most {limit} are read")
                with zf.open(member) as f:
                    out[member] = f.read(limit + 1)  # the header's size may lie
                if len(out[member]) > limit:
                    raise IODAError(f"{path.name}: {member!r} unpacks to over {limit} bytes")
            return out
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError) as exc:
        if isinstance(exc, IODAError):
            raise
        raise IODAError(f"{path.name} is not a readable policy zip: {exc}") from exc


def _parse_array(text: Any) -> np.ndarray | None:
    """A 1-D array from numpy's ``str()`` of it (``'[-1. -1.]'``); None if it is not one."""
    if not isinstance(text, str) or not (text.startswith("[") and text.endswith("]")):
        return None
    try:
        return np.array([float(t) for t in text[1:-1].split()], dtype=np.float32)
    except ValueError:  # e.g. numpy's "..." summary of a long array
        return None


def _box(data: dict, key: str, name: str) -> dict:
    space = data.get(key)
    kind = space.get(":type:") if isinstance(space, dict) else None
    shape = space.get("_shape") if isinstance(space, dict) else None
    if kind not in _BOX_TYPES or not isinstance(shape, list) or len(shape) != 1:
        raise IODAError(f"{name}: {key} must be a flat gymnasium Box (shape (d,)); the file "
                        f"says type {kind!r} shape {shape!r}")
    return space


def _check_policy(data: dict, name: str) -> str:
    """Refuse what the numpy actor does not compute; return the activation's name."""
    policy_class = data.get("policy_class")
    init = policy_class.get("__init__") if isinstance(policy_class, dict) else None
    if not (isinstance(init, str) and init.startswith("<function SACPolicy.__init__")):
        raise IODAError(f"{name}: only SAC 'MlpPolicy' (SACPolicy) files are supported; "
                        f"the file's policy_class.__init__ is {init!r}")
    kwargs = data.get("policy_kwargs") or {}
    if not isinstance(kwargs, dict):
        raise IODAError(f"{name}: policy_kwargs must be a JSON object, got {kwargs!r}")
    if data.get("use_sde") or kwargs.get("use_sde"):
        raise IODAError(f"{name}: gSDE policies (use_sde=True) are not supported")
    extractor = kwargs.get("features_extractor_class")
    if extractor is not None and "FlattenExtractor" not in str(extractor):
        raise IODAError(f"{name}: features extractor {extractor!r} is not supported; only "
                        "the default FlattenExtractor")
    activation = kwargs.get("activation_fn", "<class 'torch.nn.modules.activation.ReLU'>")
    match = _ACTIVATION.fullmatch(str(activation))
    if match is None:
        raise IODAError(f"{name}: activation_fn {activation!r} is not a torch.nn activation class")
    return match.group(1)


def _net_arch(data: dict) -> list[int]:
    arch = (data.get("policy_kwargs") or {}).get("net_arch")
    if isinstance(arch, dict):
        arch = arch.get("pi")
    return [256, 256] if arch is None else arch  # SACPolicy's default


def _read_weights(raw: bytes, name: str) -> tuple[list[tuple[np.ndarray, np.ndarray]], tuple]:
    import torch

    try:
        state = torch.load(io.BytesIO(raw), weights_only=True, map_location="cpu")
    except Exception as exc:  # a crafted file can make torch's reader raise almost anything
        raise IODAError(f"{name}: policy.pth is not a readable weights-only torch file: {exc}") from exc
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise IODAError(f"{name}: policy.pth must hold a dict of tensors, got {type(state).__name__}")
    actor = {k: v for k, v in state.items() if isinstance(k, str) and k.startswith("actor.")}
    latent = {k: _LATENT.fullmatch(k) for k in actor if not k.startswith("actor.mu")}
    unknown = sorted(k for k, m in latent.items() if m is None and k not in _ACTOR_KEYS)
    if unknown or not {"actor.mu.weight", "actor.mu.bias"} <= actor.keys():
        raise IODAError(f"{name}: policy.pth is not a SAC MlpPolicy actor: expected keys "
                        "actor.latent_pi.<i>.weight/bias and actor.mu.weight/bias; "
                        f"unexpected {unknown}, all actor keys {sorted(actor)}")

    def array(key: str) -> np.ndarray:
        if key not in actor:
            raise IODAError(f"{name}: policy.pth lacks {key!r}")
        if not actor[key].is_floating_point():
            raise IODAError(f"{name}: {key} has dtype {actor[key].dtype}, expected floating point")
        return actor[key].detach().to(torch.float32).numpy()

    indices = sorted({int(m.group(1)) for m in latent.values() if m is not None})
    if indices != list(range(0, 2 * len(indices), 2)):  # Linear layers, an activation between
        raise IODAError(f"{name}: actor.latent_pi Linear layers are at indices {indices}, "
                        "expected 0, 2, 4, ...")
    hidden = [(array(f"actor.latent_pi.{i}.weight"), array(f"actor.latent_pi.{i}.bias")) for i in indices]
    return hidden, (array("actor.mu.weight"), array("actor.mu.bias"))


def _bounds(space: dict, name: str, dim: int, low, high) -> tuple[np.ndarray, np.ndarray]:
    """The caller's bounds where given (they must agree with the file's readable ones), else the file's."""
    out = []
    for key, given in (("low", low), ("high", high)):
        in_file = _parse_array(space.get(key))
        if in_file is not None and in_file.shape != (dim,):
            in_file = None
        if given is None:
            if in_file is None:
                raise IODAError(f"{name}: the action space's {key!r} is not readable in the file "
                                f"(got {space.get(key)!r}); pass action_{key}=")
            out.append(in_file)
            continue
        given = np.asarray(given, dtype=np.float32)
        if given.ndim == 0:
            given = np.full(dim, given, dtype=np.float32)
        if in_file is not None and (given.shape != in_file.shape
                                    or not np.allclose(given, in_file, rtol=1e-6, atol=1e-6)):
            raise IODAError(f"{name}: action_{key}={given.tolist()} disagrees with the file's "
                            f"action space {key} {in_file.tolist()}")
        out.append(given)
    return out[0], out[1]


def load_sac_actor(path: str | os.PathLike, action_low=None, action_high=None) -> SACActor:
    """The deterministic actor of an SB3 SAC ``MlpPolicy`` zip, loaded without unpickling.

    Actions equal ``SAC.load(path).predict(obs, deterministic=True)[0]`` (to float32
    rounding) for flat Box observation and action spaces.

    Args:
        path: an SB3 ``.zip`` as written by ``SAC.save``.
        action_low: the action space's lower bounds; by default read from the file.
        action_high: the action space's upper bounds; by default read from the file.

    Returns:
        A [SACActor][ioda.core.sac_actor.SACActor] mapping ``(d,)`` or ``(n, d)`` to actions.

    Raises:
        IODAError: the file is missing, not a zip, too large, not a SAC MlpPolicy, holds
            non-finite or inconsistently shaped weights, or its readable action bounds
            disagree with ``action_low``/``action_high``.

    Example:
        >>> from ioda.tasks.nav2d import policy_path  # doctest: +SKIP
        >>> load_sac_actor(policy_path("return"))([0.5, 0.0, 0.0, 0.0]).shape  # doctest: +SKIP
        (2,)
    """
    path = Path(path)
    name = path.name
    members = _read_members(path)
    try:
        data = json.loads(members["data"])
    except (ValueError, RecursionError) as exc:  # RecursionError: absurdly deep nesting
        raise IODAError(f"{name}: 'data' is not JSON: {exc!r}") from exc
    if not isinstance(data, dict):
        raise IODAError(f"{name}: 'data' must be a JSON object, got {type(data).__name__}")
    activation = _check_policy(data, name)
    obs_space, act_space = _box(data, "observation_space", name), _box(data, "action_space", name)
    hidden, mu = _read_weights(members["policy.pth"], name)
    sizes = [w.shape[0] for w, _ in hidden]
    if sizes != _net_arch(data):
        raise IODAError(f"{name}: actor hidden layers {sizes} disagree with net_arch {_net_arch(data)}")
    in_dim = (hidden[0][0] if hidden else mu[0]).shape[1]
    if [in_dim, mu[0].shape[0]] != [obs_space["_shape"][0], act_space["_shape"][0]]:
        raise IODAError(f"{name}: the weights do not fit the spaces: observation shape "
                        f"{obs_space['_shape']}, action shape {act_space['_shape']}")
    low, high = _bounds(act_space, name, mu[0].shape[0], action_low, action_high)
    return SACActor(hidden, mu, low, high, activation=activation, name=name)
