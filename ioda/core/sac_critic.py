"""The critic of a stable-baselines3 SAC policy zip, read without running any code from it.

An SB3 SAC ``policy.pth`` holds the twin critics beside the actor (``critic.qf0.*``,
``critic.qf1.*``): each an MLP on the observation concatenated with the action scaled
to [-1, 1]. [load_sac_critic][ioda.core.sac_critic.load_sac_critic] reads them the way
[load_sac_actor][ioda.core.policy_files.load_sac_actor] reads the actor (the zip's
members with size limits, the weights with ``torch.load(weights_only=True)``); the
[SACCritic][ioda.core.sac_critic.SACCritic] is SB3's ``min(qf0, qf1)`` in numpy.
"""

from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.policy_files import _box, _check_policy, _parse_array, _read_members
from ioda.core.sac_actor import ACTIVATIONS

_CRITIC = re.compile(r"critic\.qf(\d+)\.(\d+)\.(weight|bias)")


class SACCritic:
    """``Q(s, a)``: the smaller of SAC's twin critics, at actions in the env's units.

    Args:
        nets: per critic, its ``(weight, bias)`` layers, weights ``(out, in)`` as in torch.
        action_low: lower bound of each action axis (the actions are scaled to [-1, 1]).
        action_high: upper bound of each action axis.
        activation: name of the hidden activation, a key of `ioda.core.sac_actor.ACTIVATIONS`.

    Example:
        >>> q = SACCritic([[(np.ones((1, 3)), np.zeros(1))]], [-1.0], [1.0])
        >>> q(np.zeros((1, 2)), np.ones((1, 1))).tolist()
        [1.0]
    """

    def __init__(self, nets, action_low, action_high, activation: str = "ReLU"):
        self.nets = [[(np.asarray(w, np.float32).T, np.asarray(b, np.float32)) for w, b in net]
                     for net in nets]
        self.low = np.asarray(action_low, dtype=np.float32).reshape(-1)
        self.high = np.asarray(action_high, dtype=np.float32).reshape(-1)
        self.activation = activation
        self._act = ACTIVATIONS[activation]

    def __call__(self, obs, actions) -> np.ndarray:
        """``(n,)`` values of the actions ``(n, a)`` at the observations ``(n, d)``."""
        obs = np.asarray(obs, dtype=np.float32).reshape(len(actions), -1)
        scaled = 2 * (np.asarray(actions, dtype=np.float32) - self.low) / (self.high - self.low) - 1
        x0 = np.concatenate([obs, scaled.reshape(len(obs), -1)], axis=1)
        values = []
        for net in self.nets:
            x = x0
            for w, b in net[:-1]:
                x = self._act(x @ w + b)
            values.append((x @ net[-1][0] + net[-1][1])[:, 0])
        return np.min(values, axis=0).astype(np.float64)


def load_sac_critic(path: str | os.PathLike) -> SACCritic:
    """The twin critic of an SB3 SAC ``MlpPolicy`` zip, loaded without unpickling.

    Raises:
        IODAError: the file is not a readable SAC policy zip, or holds no critic.
    """
    import torch

    path = Path(path)
    name = path.name
    members = _read_members(path)
    try:
        data = json.loads(members["data"])
    except (ValueError, RecursionError) as exc:
        raise IODAError(f"{name}: 'data' is not JSON: {exc!r}") from exc
    activation = _check_policy(data, name)
    space = _box(data, "action_space", name)
    low, high = _parse_array(space.get("low")), _parse_array(space.get("high"))
    if low is None or high is None:
        raise IODAError(f"{name}: the action space's bounds are not readable in the file")
    try:
        state = torch.load(io.BytesIO(members["policy.pth"]), weights_only=True, map_location="cpu")
    except Exception as exc:  # a crafted file can make torch's reader raise almost anything
        raise IODAError(f"{name}: policy.pth is not a readable weights-only torch file: {exc}") from exc
    layers: dict[int, dict[int, dict[str, np.ndarray]]] = {}
    for key, value in state.items():
        match = _CRITIC.fullmatch(key) if isinstance(key, str) else None
        if match:
            q, i, part = int(match.group(1)), int(match.group(2)), match.group(3)
            layers.setdefault(q, {}).setdefault(i, {})[part] = value.detach().float().numpy()
    if not layers:
        raise IODAError(f"{name}: policy.pth holds no critic (critic.qf<i>.<j>.weight)")
    nets = [[(net[i]["weight"], net[i]["bias"]) for i in sorted(net)] for _, net in sorted(layers.items())]
    return SACCritic(nets, low, high, activation)
