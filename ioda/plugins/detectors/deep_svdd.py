"""Deep SVDD (Ruff et al., 2018): the paper's OOD detector.

A bias-free MLP maps states to a feature space where the history D is pulled toward a
fixed center c; the score is the squared distance to c. Training runs in torch (imported
only then, so registering the plugin stays cheap); scoring runs a numpy forward pass of
the trained weights, so one control step does not pay torch's per-call overhead.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, read_npz
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import safe_mean, safe_std
from ioda.core.validation import check_fitted, check_fitted_finite, check_ints
from ioda.plugins.training_params import check_training_params

if TYPE_CHECKING:
    from torch import nn

_FORMAT = "ioda.deep_svdd.v1"
# Up to this many states are scored by a compiled loop (equal to rounding), more by numpy.
_COMPILED_ROWS = 16


class DeepSVDD(Detector):
    """One-class Deep SVDD with a bias-free leaky-ReLU MLP.

    Biases are left out (and so is a bounded output) so the network cannot map every
    input to c, the trivial solution Ruff et al. rule out. c is the mean embedding of D
    under the initial weights, with near-zero coordinates pushed to +-``eps``.

    Args:
        hidden_dims: widths of the layers; the last is the feature dimension.
        epochs: passes over D.
        batch_size: states per gradient step.
        lr: Adam learning rate.
        weight_decay: L2 penalty on the weights (the objective's regulariser).
        quantile: the threshold is this quantile of the scores on D.
        seed: seeds the initial weights and the batch order.
        progress: show a progress bar while training: True, False, or None (the default)
            to show it when stderr is a terminal (a fit at the prompt), not in a log.
    """

    name: ClassVar[str] = "deep_svdd"
    test_params: ClassVar[dict[str, Any]] = {"epochs": 5}
    cosmetic_params: ClassVar[frozenset[str]] = frozenset({"progress"})
    cacheable: ClassVar[bool] = True
    # A grown D is followed by a background refit with the same seed, not by a few epochs
    # on the new states from the current weights: the refit equals a fit on the grown D
    # (reproducible, testable), where fine-tuning on the new states alone, around a
    # centre fixed by the first fit, drifts toward them and away from the rest of D.
    extend_strategy: ClassVar[str] = "refit"

    def __init__(self, hidden_dims: tuple[int, ...] = (64, 32), epochs: int = 20,
                 batch_size: int = 256, lr: float = 1e-3, weight_decay: float = 1e-6,
                 quantile: float = 0.99, seed: int = 0, progress: bool | None = None):
        super().__init__(quantile=quantile)
        self.hidden_dims = hidden_dims
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.seed = seed
        self.progress = progress

    def _network(self, dim: int) -> nn.Sequential:
        from torch import nn

        layers: list[nn.Module] = []
        widths = [dim, *[int(w) for w in self.hidden_dims]]
        for i, (a, b) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
            layers.append(nn.Linear(a, b, bias=False))
            if i < len(widths) - 2:
                layers.append(nn.LeakyReLU(0.1))
        return nn.Sequential(*layers)

    def _check_params(self) -> None:
        check_ints("hidden_dims", self.hidden_dims, low=1, min_len=1, owner=self)
        check_training_params(self)

    def _fit(self, X: np.ndarray) -> None:
        self._check_params()
        import torch
        from torch import nn
        from tqdm.auto import tqdm

        # safe_std: states of 1e300 would overflow X.std to inf, so every state would be
        # standardised to 0 and score alike.
        self.mean_ = safe_mean(X)
        self.scale_ = safe_std(X) + 1e-8
        check_fitted_finite("the standardisation (mean, scale)", [*self.mean_, *self.scale_],
                            owner=self, cause="the states are too large to standardise")
        Z = torch.as_tensor((X - self.mean_) / self.scale_, dtype=torch.float32)
        generator = torch.Generator().manual_seed(self.seed)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            net = self._network(X.shape[1])
        with torch.no_grad():
            center = net(Z).mean(0)
            eps = 0.1
            center[(center.abs() < eps) & (center < 0)] = -eps
            center[(center.abs() < eps) & (center >= 0)] = eps
        optimiser = torch.optim.Adam(net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        self.losses_ = []
        quiet = None if self.progress is None else not self.progress  # None: a terminal only
        for _ in tqdm(range(self.epochs), desc="deep_svdd", disable=quiet):
            order = torch.randperm(len(Z), generator=generator)
            total = 0.0
            for start in range(0, len(Z), self.batch_size):
                batch = Z[order[start : start + self.batch_size]]
                loss = ((net(batch) - center) ** 2).sum(1).mean()
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                total += loss.item() * len(batch)
            self.losses_.append(total / len(Z))
        self.weights_ = [m.weight.detach().numpy().T.astype(np.float64).copy()
                         for m in net if isinstance(m, nn.Linear)]
        self.center_ = center.numpy().astype(np.float64)
        check_fitted_finite("the network", np.concatenate([W.ravel() for W in self.weights_]),
                            owner=self, cause=f"training diverged (lr={self.lr}); lower lr")

    def _score(self, X: np.ndarray) -> np.ndarray:
        if len(X) <= _COMPILED_ROWS:  # a control step: numpy's per-call overhead dominates
            kernels = _kernels()
            try:
                return kernels.svdd_scores(X, self.mean_, self.scale_, tuple(self.weights_),
                                           self.center_)
            except kernels.NumbaError:  # weights of mixed array types: the numpy pass below
                pass
        # A batch: fewer numpy calls and no temporaries beyond one per layer. Bit-for-bit
        # the same as ``np.where(h > 0, h, 0.1 * h)`` for the leaky ReLU and
        # ``((h - c) ** 2).sum(1)`` for the score.
        h = X - self.mean_
        h /= self.scale_
        weights = self.weights_
        for W in weights[:-1]:
            h = h @ W
            np.maximum(h, h * 0.1, out=h)
        h = h @ weights[-1]
        h -= self.center_
        h *= h
        return h.sum(1)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the fitted detector to `.npz`, whole or not at all."""
        check_fitted(self, "threshold_")
        arrays = {f"weight_{i}": W for i, W in enumerate(self.weights_)}
        arrays.update(mean=self.mean_, scale=self.scale_, center=self.center_,
                      threshold=np.array(self.threshold_), format=np.array(_FORMAT),
                      params=np.array(json.dumps(self.get_params(deep=False))))
        if getattr(self, "decision_scores_", None) is not None:  # absent from older files
            arrays["decision_scores"] = self.decision_scores_
        return atomic_write(path, lambda f: np.savez(f, **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike) -> DeepSVDD:
        """Read a detector written by `save`; never unpickles."""
        path = Path(path)
        data = read_npz(path, "Deep SVDD")
        if str(data.get("format")) != _FORMAT:
            raise IODAError(f"{path.name} is not an ioda Deep SVDD file ({_FORMAT})")
        n = sum(1 for f in data if f.startswith("weight_"))
        missing = [f for f in ("mean", "scale", "center", "threshold") if f not in data]
        if n == 0 or missing:
            raise IODAError(f"{path.name} is an incomplete Deep SVDD file: missing {missing or 'weights'}")
        params = json.loads(str(data["params"])) if "params" in data else {}
        params["hidden_dims"] = tuple(int(data[f"weight_{i}"].shape[1]) for i in range(n))
        det = cls(**{k: v for k, v in params.items() if k in cls.default_params()})
        det.weights_ = [data[f"weight_{i}"] for i in range(n)]
        det.mean_, det.scale_ = data["mean"], data["scale"]
        det.center_, det.threshold_ = data["center"], data["threshold"]
        if "decision_scores" in data:
            det.decision_scores_ = data["decision_scores"]
        arrays = [*det.weights_, det.mean_, det.scale_, det.center_, det.threshold_,
                  *([det.decision_scores_] if "decision_scores" in data else [])]
        if any(a.dtype.kind != "f" or not np.isfinite(a).all() for a in arrays):
            raise IODAError(f"{path.name} holds non-float or non-finite values (weights, mean, "
                            "scale, center or threshold): a detector fitted from it would flag "
                            "nothing or everything")
        det.threshold_ = float(det.threshold_)
        det.dim_ = len(det.mean_) if det.mean_.ndim == 1 else -1
        shapes_ok = det.dim_ > 0 and all(W.ndim == 2 for W in det.weights_) and \
            det.scale_.shape == det.mean_.shape and det.weights_[0].shape[0] == det.dim_ and all(
                a.shape[1] == b.shape[0] for a, b in zip(det.weights_[:-1], det.weights_[1:], strict=True)
            ) and det.center_.shape == (det.weights_[-1].shape[1],) and det.threshold_ >= 0
        if not shapes_ok:
            raise IODAError(f"{path.name} has inconsistent weight shapes (or a negative threshold)")
        if not (det.scale_ > 0).all():
            raise IODAError(f"{path.name} holds a scale of 0 or below: {det.scale_.tolist()}")
        return det


@functools.cache
def _kernels():
    """The compiled kernels, imported on first use: registering the plugin loads no numba."""
    from ioda.plugins.detectors import kernels

    return kernels


@hookimpl
def register_detectors():
    return [DeepSVDD]
