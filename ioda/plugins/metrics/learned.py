"""A learned metric: ||phi(s) - phi(s')||_2 with phi a small network trained on the history D.

Why this objective. IODA projects an unfamiliar state s onto the state of D the user
would call closest, and the projection is right when the policy then does there what the
user expects, i.e. what it did in the familiar states around s. So two states should be
close when they play the same part in the task, not when their coordinates happen to be
near (an axis with a large range but no bearing on the task dominates L1 or L2). D holds
no labels of "same part in the task", but it holds two signals of it:

* **Time** (always available, self-supervised). States a few steps apart along one
  rollout are, almost by definition, the same moment of the task. Time-contrastive
  learning (Sermanet et al., 2018, TCN) turns this into a loss: for an anchor state, the
  states within ``window`` steps of it in its own episode are positives; every other
  state in the batch is a negative. Features that change smoothly along rollouts (task
  progress, the robot's pose) are kept; features that jitter from step to step (sensor
  noise, irrelevant clutter) carry no information about the positives and are dropped.
* **Behaviour** (when ``History.actions`` is recorded). States where the policy took
  similar actions are close, which is the paper's ``d(W(s), T(s, u . pi(s')))`` read
  directly: the imagined state should make the policy act as it did.

Both are written as one InfoNCE-style loss. The network defines, for each anchor i, a
distribution over the other states j of the batch, ``q_ij = softmax_j(-||phi_i - phi_j||^2)``;
the loss is ``KL(t_i || q_i)`` where the target ``t_i`` is uniform over i's temporal
positives, mixed with weight ``action_weight`` with ``softmax_j(-||a_i - a_j||^2 / h)``
(``h`` a tenth of the batch's median squared action distance) when actions are given.
A KL of 0 would be perfect. The squared L2 in the logits is the distance the searches
later index, so what is trained is exactly what is searched. A contrastive loss
(negatives push apart) cannot collapse phi to a point, which a pure "pull positives
together" loss would.

Data. [`Learned.fit`][ioda.plugins.metrics.learned.Learned.fit] takes only states (the
[`Metric`][ioda.core.base.Metric] contract), so it
treats consecutive rows as one rollout; a few false positives across episode boundaries
are the price. [`Learned.fit_history`][ioda.plugins.metrics.learned.Learned.fit_history]
(the metric declares `fits_history`, so [`ioda.build`][ioda.core.build.build] calls it)
uses `History.episode_ids` and `actions`.

Cost. Training runs in torch (imported only then, so registering the plugin stays
cheap); the embedding is a numpy forward pass of the
trained weights with D's standardisation folded into the first layer, a few
microseconds for one state. One epoch is ``ceil(n / batch_size)`` gradient steps but at
least ``_MIN_STEPS_PER_EPOCH``, so a small D still gets a useful number of updates while
a large one is not over-trained per epoch.

Train from the command line (with a progress bar):

    python -m ioda.plugins.metrics.learned --history D.npz --out phi.npz --epochs 20

then use ``metric=learned`` with ``weights=phi.npz`` to skip training.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ioda.core.base import Metric
from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, read_npz
from ioda.core.history import History
from ioda.core.hookspecs import hookimpl
from ioda.core.numerics import check_span, safe_mean, safe_std
from ioda.core.validation import (
    as_states,
    check_fitted,
    check_fitted_finite,
    check_float,
    check_int,
    check_ints,
    check_str,
)
from ioda.plugins.training_params import check_training_params

if TYPE_CHECKING:
    import torch
    from torch import nn

_FORMAT = "ioda.learned_metric.v1"
_SLOPE = 0.1  # leaky ReLU: piecewise linear, so phi keeps growing (not saturating) outside D
_MIN_STEPS_PER_EPOCH = 10
_ACTION_BANDWIDTH = 0.1  # action kernel width, relative to the batch's median squared distance
_EXCLUDED = -1e9  # logit of an anchor against itself: never a candidate


def _standard_scale(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, std = safe_mean(X), safe_std(X)  # finite for states of 1e300 too
    # An axis constant in D (a fixed goal, say) is left unscaled rather than divided by ~0.
    return mean, np.where(std > 1e-8 * max(float(std.max()), 1e-300), std, 1.0)


class Learned(Metric):
    """L2 distance in the embedding of a small MLP trained time-contrastively on D.

    Args:
        hidden_dims: widths of the hidden layers (leaky ReLU); ``()`` gives a linear map.
        embed_dim: dimension of the embedding phi(s), the space the searches index.
        window: states at most this many steps apart in one episode are positives.
        epochs: training passes; see the module docstring for the steps in one.
        batch_size: anchors per gradient step (each brings one sampled positive).
        lr: Adam learning rate.
        action_weight: in [0, 1], share of the behavioural target when actions are given
            to `fit`/`fit_history`; 0 ignores actions.
        weight_decay: L2 penalty on the weights, which keeps phi smooth between the states
            of D.
        seed: seeds the initial weights and the batches; equal seeds give equal metrics.
        weights: path of a file written by `save`; `fit` then loads it instead of
            training (the file sets the architecture) and checks the state dimension.
        progress: show a progress bar while training.

    Example:
        >>> from ioda.core.synthetic import trajectories
        >>> m = Learned(epochs=2).fit(trajectories(300, 4).states)
        >>> m.embed(np.zeros(4)).shape
        (1, 16)
    """

    name: ClassVar[str] = "learned"
    p: ClassVar[float] = 2
    fits_history: ClassVar[bool] = True
    test_params: ClassVar[dict[str, Any]] = {"epochs": 3}
    cosmetic_params: ClassVar[frozenset[str]] = frozenset({"progress"})
    cacheable: ClassVar[bool] = True
    file_params: ClassVar[tuple[str, ...]] = ("weights",)  # keyed by content (ioda.core.cache)

    def __init__(self, hidden_dims: tuple[int, ...] = (64, 64), embed_dim: int = 16, window: int = 3,
                 epochs: int = 20, batch_size: int = 128, lr: float = 1e-3, action_weight: float = 0.5,
                 weight_decay: float = 1e-4, seed: int = 0, weights: str | None = None,
                 progress: bool = False):
        self.hidden_dims = hidden_dims
        self.embed_dim = embed_dim
        self.window = window
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.action_weight = action_weight
        self.weight_decay = weight_decay
        self.seed = seed
        self.weights = weights
        self.progress = progress

    # -- fitting ---------------------------------------------------------------------------

    def fit(self, X, y=None, *, episode_ids=None, actions=None) -> Learned:
        """Train phi on the states `X` `(n, d)` (or load `weights`); returns `self`.

        Args:
            X: the history's states, at least 2.
            y: ignored; there for scikit-learn's `fit(X, y=None)` convention.
            episode_ids: `(n,)` integers. Without them the rows are taken as one rollout
                in time order; with them, rows of one episode are taken in their order
                in `X`.
            actions: `(n, a)` actions, which add the behavioural target.
        """
        X = as_states(X, name="history", min_rows=2)
        if self.weights is not None:
            return self._load_into(check_str("weights", self.weights, owner=self), X)
        ids = np.zeros(len(X), dtype=np.int64) if episode_ids is None else np.asarray(episode_ids)
        if ids.shape != (len(X),) or ids.dtype.kind not in "iu":
            raise IODAError(f"episode_ids must be integers of shape ({len(X)},), got {ids.dtype} {ids.shape}")
        A = None
        if actions is not None and self.action_weight > 0:
            A = as_states(actions, name="actions")
            if len(A) != len(X):
                raise IODAError(f"actions must have {len(X)} rows like the states, got {len(A)}")
        self._check_params()
        self._train(X, ids, A)
        return self

    def fit_history(self, history: History) -> Learned:
        """`fit` on a [`History`][ioda.core.history.History], using its episode ids and actions."""
        if not isinstance(history, History):
            raise IODAError(f"fit_history takes an ioda.History, got {type(history).__name__}")
        return self.fit(history.states, episode_ids=history.episode_ids, actions=history.actions)

    def _check_params(self) -> None:
        check_ints("hidden_dims", self.hidden_dims, low=1, owner=self)  # () is a linear map
        check_int("embed_dim", self.embed_dim, low=1, owner=self)
        check_int("window", self.window, low=1, owner=self)
        check_float("action_weight", self.action_weight, low=0, high=1, owner=self)
        check_training_params(self, min_batch_size=2)

    def _network(self, dim: int) -> nn.Sequential:
        from torch import nn

        widths = [dim, *[int(w) for w in self.hidden_dims], int(self.embed_dim)]
        layers: list[nn.Module] = []
        for a, b in zip(widths[:-1], widths[1:], strict=True):
            layers += [nn.Linear(a, b), nn.LeakyReLU(_SLOPE)]
        return nn.Sequential(*layers[:-1])

    def _train(self, X: np.ndarray, ids: np.ndarray, actions: np.ndarray | None) -> None:
        import torch
        from torch import nn
        from tqdm.auto import tqdm

        # Group episodes into contiguous blocks (stable: time order within an episode kept),
        # so "within `window` steps" is "within `window` rows of the same block".
        order = np.argsort(ids, kind="stable")
        ep = ids[order]
        cuts = np.flatnonzero(np.diff(ep)) + 1
        starts, ends = np.r_[0, cuts], np.r_[cuts, len(ep)] - 1
        first = np.repeat(starts, ends - starts + 1)
        last = np.repeat(ends, ends - starts + 1)
        pool = np.flatnonzero(last > first)  # anchors need a neighbour in their episode
        if len(pool) == 0:
            raise IODAError("the learned metric needs at least one episode with 2 or more states; "
                            "every episode in this history has a single state")
        self.mean_, self.scale_ = _standard_scale(X)
        Z = torch.as_tensor((X[order] - self.mean_) / self.scale_, dtype=torch.float32)
        if actions is not None:
            a_mean, a_scale = _standard_scale(actions)
            A = torch.as_tensor((actions[order] - a_mean) / a_scale, dtype=torch.float32)
        w, lam = int(self.window), float(self.action_weight) if actions is not None else 0.0
        batch = min(int(self.batch_size), len(pool))
        steps = max(math.ceil(len(pool) / batch), _MIN_STEPS_PER_EPOCH)

        rng = np.random.default_rng(self.seed)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            net = self._network(X.shape[1])
        optimiser = torch.optim.Adam(net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        self.losses_ = []
        bar = tqdm(range(int(self.epochs)), desc="learned metric", disable=not self.progress)
        for _ in bar:
            total = 0.0
            for _ in range(steps):
                anchor = rng.choice(pool, size=batch, replace=False)
                lo = np.maximum(first[anchor], anchor - w)
                hi = np.minimum(last[anchor], anchor + w)
                pos = lo + (rng.random(batch) * (hi - lo)).astype(np.int64)
                pos += pos >= anchor  # uniform over the window, the anchor itself skipped
                cand = np.concatenate([anchor, pos])
                gap = np.abs(anchor[:, None] - cand[None, :])
                itself = torch.as_tensor(gap == 0)
                near = (ep[anchor][:, None] == ep[cand][None, :]) & (gap <= w) & (gap > 0)
                near = near.astype(np.float32)
                target = torch.from_numpy(near / near.sum(1, keepdims=True))
                if lam > 0:
                    target = (1 - lam) * target + lam * self._action_target(A, anchor, cand, itself)
                E = net(Z[cand])
                sq = (E * E).sum(1)
                d2 = (sq[:batch, None] + sq[None, :] - 2 * E[:batch] @ E.T).clamp_min(0)
                logp = torch.log_softmax((-d2).masked_fill(itself, _EXCLUDED), dim=1)
                plogp = torch.where(target > 0, target * target.clamp_min(1e-30).log(), 0.0)
                loss = (plogp - target * logp).sum(1).mean()
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                total += loss.item()
            self.losses_.append(total / steps)
            bar.set_postfix(loss=f"{self.losses_[-1]:.4f}")
        linear = [m for m in net if isinstance(m, nn.Linear)]
        self.weights_ = [m.weight.detach().numpy().T.astype(np.float64) for m in linear]
        self.biases_ = [m.bias.detach().numpy().astype(np.float64) for m in linear]
        check_fitted_finite("the network", np.concatenate([a.ravel() for a in self.weights_ + self.biases_]),
                            owner=self, cause=f"training diverged (lr={self.lr}); lower lr")
        self._compile(X.shape[1])
        check_span(self._embed(X), self.p, owner=self)

    @staticmethod
    def _action_target(A: torch.Tensor, anchor: np.ndarray, cand: np.ndarray,
                       itself: torch.Tensor) -> torch.Tensor:
        import torch

        d2 = torch.cdist(A[anchor], A[cand]).pow(2)
        h = max(float(d2[~itself].median()) * _ACTION_BANDWIDTH, 1e-12)
        return torch.softmax((-d2 / h).masked_fill(itself, _EXCLUDED), dim=1)

    def _compile(self, dim: int) -> None:
        """Fold the standardisation into the first layer, for the hot path."""
        W0, b0 = self.weights_[0], self.biases_[0]
        first = (W0 / self.scale_[:, None], b0 - (self.mean_ / self.scale_) @ W0)
        self._layers = [first, *zip(self.weights_[1:], self.biases_[1:], strict=True)]
        self.dim_ = dim

    # -- the embedding ---------------------------------------------------------------------

    def _embed(self, X: np.ndarray) -> np.ndarray:
        h = X
        for W, b in self._layers[:-1]:
            h = h @ W + b
            h = np.maximum(h, _SLOPE * h)
        W, b = self._layers[-1]
        return h @ W + b

    # -- files -----------------------------------------------------------------------------

    def save(self, path: str | os.PathLike) -> Path:
        """Write the trained weights to ``.npz`` (no pickle), whole or not at all."""
        check_fitted(self, "dim_")
        arrays = {f"weight_{i}": W for i, W in enumerate(self.weights_)}
        arrays.update({f"bias_{i}": b for i, b in enumerate(self.biases_)})
        arrays.update(mean=self.mean_, scale=self.scale_, losses=np.asarray(self.losses_, dtype=np.float64),
                      window=np.array(int(self.window)), format=np.array(_FORMAT))
        return atomic_write(path, lambda f: np.savez(f, **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike) -> Learned:
        """Read a metric written by `save`; never unpickles, checks every shape."""
        path = Path(path)
        data = read_npz(path, "learned metric")
        if "format" not in data or data["format"].shape != () or str(data["format"]) != _FORMAT:
            raise IODAError(f"{path.name} is not an ioda learned metric file (expected format {_FORMAT!r}, "
                            f"got arrays {sorted(data)})")
        n = sum(1 for key in data if key.startswith("weight_"))
        needed = [f"weight_{i}" for i in range(n)] + [f"bias_{i}" for i in range(n)]
        missing = [key for key in (*needed, "mean", "scale", "window") if key not in data]
        if n == 0 or missing:
            raise IODAError(f"{path.name} is an incomplete learned metric file: "
                            f"missing {missing or 'weights'}")
        weights = [data[f"weight_{i}"] for i in range(n)]
        biases = [data[f"bias_{i}"] for i in range(n)]
        mean, scale, window = data["mean"], data["scale"], data["window"]
        arrays = [*weights, *biases, mean, scale]
        if any(a.dtype.kind != "f" or not np.isfinite(a).all() for a in arrays):
            raise IODAError(f"{path.name} holds non-float or non-finite weights")
        dim = mean.shape[0] if mean.ndim == 1 else -1
        widths = [dim, *(W.shape[1] if W.ndim == 2 else -1 for W in weights)]
        shapes_ok = (
            dim > 0 and scale.shape == (dim,) and (scale > 0).all()
            and window.shape == () and window.dtype.kind in "iu" and window >= 1
            and all(W.shape == (a, b) for W, a, b in zip(weights, widths[:-1], widths[1:], strict=True))
            and all(bb.shape == (W.shape[1],) for W, bb in zip(weights, biases, strict=True))
        )
        if not shapes_ok:
            raise IODAError(f"{path.name} has inconsistent weight shapes: mean {mean.shape}, scale "
                            f"{scale.shape}, window {window.shape}, weights {[W.shape for W in weights]}, "
                            f"biases {[bb.shape for bb in biases]}")
        metric = cls(hidden_dims=tuple(int(W.shape[1]) for W in weights[:-1]),
                     embed_dim=int(weights[-1].shape[1]), window=int(window), weights=str(path))
        metric.weights_ = [W.astype(np.float64) for W in weights]
        metric.biases_ = [bb.astype(np.float64) for bb in biases]
        metric.mean_, metric.scale_ = mean.astype(np.float64), scale.astype(np.float64)
        metric.losses_ = [float(v) for v in data.get("losses", np.zeros(0)).ravel()]
        metric._compile(dim)
        return metric

    def _load_into(self, weights: str, X: np.ndarray) -> Learned:
        loaded = type(self).load(weights)
        dim = X.shape[1]
        if loaded.dim_ != dim:
            raise IODAError(f"the weights in {Path(self.weights).name} are for {loaded.dim_}-dimensional "
                            f"states, but the history has dimension {dim}")
        for key in ("weights_", "biases_", "mean_", "scale_", "losses_"):
            setattr(self, key, getattr(loaded, key))
        self._compile(dim)
        check_span(self._embed(X), self.p, owner=self)
        return self


def main(argv: list[str] | None = None) -> int:
    """Train a learned metric on a saved history and write its weights."""
    parser = argparse.ArgumentParser(prog="python -m ioda.plugins.metrics.learned", description=main.__doc__)
    parser.add_argument("--history", required=True, help="history .npz (as written by History.save)")
    parser.add_argument("--out", required=True, help="where to write the weights (.npz)")
    defaults = Learned.default_params()
    parser.add_argument("--epochs", type=int, default=defaults["epochs"])
    parser.add_argument("--seed", type=int, default=defaults["seed"])
    parser.add_argument("--window", type=int, default=defaults["window"])
    parser.add_argument("--embed-dim", type=int, default=defaults["embed_dim"])
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1: more only slow down updates this small)")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(max(1, args.threads))
    try:
        history = History.load(args.history)
        metric = Learned(epochs=args.epochs, seed=args.seed, window=args.window, embed_dim=args.embed_dim,
                         progress=True).fit_history(history)
        out = metric.save(args.out)
    except IODAError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"trained on {len(history)} states ({history.n_episodes} episodes, "
          f"actions {'used' if history.actions is not None else 'absent'}): "
          f"loss {metric.losses_[0]:.4f} -> {metric.losses_[-1]:.4f}; wrote {out}")
    return 0


@hookimpl
def register_metrics():
    return [Learned]


if __name__ == "__main__":
    sys.exit(main())
