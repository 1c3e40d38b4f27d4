"""The deterministic actor of a stable-baselines3 SAC policy, as a numpy forward pass."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ioda.core.errors import IODAError


def _leaky_relu(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, np.float32(0.01) * x)  # torch's default negative_slope


def _elu(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0)))


def _silu(x: np.ndarray) -> np.ndarray:
    return x / (np.float32(1) + np.exp(-x))


#: The hidden-layer activations understood, by the name of their ``torch.nn`` class.
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "ReLU": lambda x: np.maximum(x, np.float32(0)),
    "Tanh": np.tanh,
    "LeakyReLU": _leaky_relu,
    "ELU": _elu,
    "SiLU": _silu,
}


def _finite(name: str, what: str, arr: np.ndarray) -> None:
    if not np.isfinite(arr).all():
        raise IODAError(f"{name}: {what} holds NaN or inf values; a usable policy has finite ones")


class SACActor:
    """``obs -> action`` of an SB3 SAC ``MlpPolicy`` with ``deterministic=True``.

    The forward pass is SB3's: float32 observation, hidden ``Linear`` layers each followed by
    the activation (``actor.latent_pi``), the mean layer (``actor.mu``), ``tanh``, then the
    rescaling from ``[-1, 1]`` to ``[action_low, action_high]``. Build one from a policy file
    with [ioda.core.policy_files.load_sac_actor][].

    Args:
        hidden: ``(weight, bias)`` of each hidden layer, weights ``(out, in)`` as in torch.
        mu: ``(weight, bias)`` of the mean layer.
        action_low: lower bound of each action axis.
        action_high: upper bound of each action axis.
        activation: name of the hidden activation, a key of `ACTIVATIONS`.
        name: what error messages call this actor (the file it came from).

    Example:
        >>> actor = SACActor([], (np.eye(2), np.zeros(2)), [-2, -2], [2, 2])
        >>> actor([0.0, 100.0]).round(3).tolist()
        [0.0, 2.0]
    """

    def __init__(self, hidden: Sequence[tuple[np.ndarray, np.ndarray]],
                 mu: tuple[np.ndarray, np.ndarray], action_low, action_high,
                 activation: str = "ReLU", name: str = "SAC actor"):
        if activation not in ACTIVATIONS:
            raise IODAError(f"{name}: activation {activation!r} is not supported; "
                            f"supported: {', '.join(ACTIVATIONS)}")
        self.name, self.activation = name, activation
        self._act = ACTIVATIONS[activation]
        layers, width = [], None
        for i, (w, b) in enumerate([*hidden, mu]):
            what = f"layer {i}" if i < len(hidden) else "the mean layer (actor.mu)"
            w, b = np.asarray(w, dtype=np.float32), np.asarray(b, dtype=np.float32)
            if w.ndim != 2:
                raise IODAError(f"{name}: {what} weight must be 2-D (out, in), got shape {w.shape}")
            if width is not None and w.shape[1] != width:
                raise IODAError(f"{name}: {what} weight has shape {w.shape}, so takes {w.shape[1]} "
                                f"inputs, but the layer before it gives {width}")
            if b.shape != (w.shape[0],):
                raise IODAError(f"{name}: {what} bias has shape {b.shape}, expected ({w.shape[0]},)")
            _finite(name, f"{what} weights", w)
            _finite(name, f"{what} bias", b)
            layers.append((np.ascontiguousarray(w.T), b))  # x @ W.T, transposed once here
            width = w.shape[0]
        self._layers = layers
        self.obs_dim: int = layers[0][0].shape[0]
        self.action_dim: int = width
        self.hidden_sizes: list[int] = [w.shape[1] for w, _ in layers[:-1]]
        low = self._bound(action_low, "action_low")
        high = self._bound(action_high, "action_high")
        if not (low < high).all():
            raise IODAError(f"{name}: action_low must be below action_high on every axis, "
                            f"got low {low.tolist()} and high {high.tolist()}")
        self.action_low, self.action_high = low, high

    def _bound(self, value, what: str) -> np.ndarray:
        arr = np.asarray(value, dtype=np.float32)
        if arr.ndim == 0:
            arr = np.full(self.action_dim, arr, dtype=np.float32)
        if arr.shape != (self.action_dim,):
            raise IODAError(f"{self.name}: {what} must be a number or have shape "
                            f"({self.action_dim},), got shape {arr.shape}")
        _finite(self.name, what, arr)
        return arr

    def __call__(self, obs) -> np.ndarray:
        """The deterministic action ``(a,)`` for an observation ``(d,)``, or ``(n, a)`` for ``(n, d)``."""
        arr = np.asarray(obs)
        if arr.dtype.kind not in "fiub" or arr.ndim not in (1, 2) or arr.shape[-1] != self.obs_dim:
            raise IODAError(f"{self.name} takes observations of shape ({self.obs_dim},) or "
                            f"(n, {self.obs_dim}), got dtype {arr.dtype} shape {arr.shape}")
        return self._forward(self._finite(arr))

    def rows(self, obs) -> np.ndarray:
        """``(n, d) -> (n, a)``, each row bit for bit ``self(row)``: one product per row.

        A batched matrix product rounds differently from a row's alone (by about 1e-7),
        which a closed loop grows into other trajectories; a vector env that must give
        the serial numbers asks for its batch this way.
        """
        arr = np.asarray(obs)
        if arr.dtype.kind not in "fiub" or arr.ndim != 2 or arr.shape[1] != self.obs_dim:
            raise IODAError(f"{self.name} takes a batch of shape (n, {self.obs_dim}), got dtype "
                            f"{arr.dtype} shape {arr.shape}")
        return self._forward(self._finite(arr)[:, None, :])[:, 0, :]

    def _finite(self, arr: np.ndarray) -> np.ndarray:
        x = arr.astype(np.float32)  # SB3's preprocessing of a flat Box observation
        if not np.isfinite(x).all():
            raise IODAError(f"{self.name}: observations must be finite, got {arr.tolist()}"
                            if arr.size <= 16 else f"{self.name}: observations must be finite")
        return x

    def _forward(self, x: np.ndarray) -> np.ndarray:
        for w, b in self._layers[:-1]:
            x = self._act(x @ w + b)
        w, b = self._layers[-1]
        scaled = np.tanh(x @ w + b)
        low, high = self.action_low, self.action_high
        return low + np.float32(0.5) * (scaled + np.float32(1)) * (high - low)  # SB3's unscale_action

    def __repr__(self) -> str:
        return (f"SACActor(obs_dim={self.obs_dim}, hidden={self.hidden_sizes}, "
                f"action_dim={self.action_dim}, activation={self.activation!r}, name={self.name!r})")
