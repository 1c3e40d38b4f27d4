"""`action_spread`: a policy-aware monitor, the spread of the policy's actions near a state.

Sentinel's temporal consistency (STAC, Agia et al., CoRL 2024) and the perturbation
tests of policy-uncertainty work share one idea: where a learned policy is on familiar
ground, nearby inputs get nearly the same action; where it extrapolates, a small change
of the input swings the action. The score of a state `s` is the standard deviation of
the policy's actions over `n_samples` copies of `s` perturbed by Gaussian noise of
`noise` times D's per-axis spread, averaged over the action `axes`. The perturbations
are drawn once at fit (seeded), so a state always gets the same score.

It declares `needs_policy`: [ioda.build][ioda.core.build.build] hands it the policy
(`policy=`; the bench passes the task's). A policy whose actions are squashed (SAC's
`tanh`) saturates far from its training data, so its actions agree there again: this
monitor sees where the policy is unstable, not how far a state is from D (pair it with
an OOD detector through `window` or read it beside one).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import check_float, check_int, check_ints, check_seed


def _probe_policy(states: np.ndarray) -> np.ndarray:
    """A policy for the conformance checks: unbounded, its sensitivity growing with |s|."""
    return states * np.abs(states)


class ActionSpread(Detector):
    """The spread of the policy's actions over perturbed copies of a state.

    Args:
        n_samples: perturbed copies per state.
        noise: the perturbation's standard deviation, in units of D's per-axis standard
            deviation.
        axes: the action axes whose spread counts (None: all).
        quantile: the threshold is this quantile of D's scores.
        seed: seed of the perturbations.
        policy: the `obs -> action` policy on a batch; None here, handed over by
            [ioda.build][ioda.core.build.build] (an explicit one is kept).

    Example:
        >>> import ioda, numpy as np
        >>> D = ioda.History(np.random.default_rng(0).normal(size=(200, 2)))
        >>> step = ioda.build(D, "action_spread", "l2", "brute", policy=lambda s: s ** 3)
        >>> bool(step.detector.predict(np.array([[4.0, 4.0]]))[0])
        True
    """

    name: ClassVar[str] = "action_spread"
    needs_policy: ClassVar[bool] = True
    fits_history: ClassVar[bool] = True
    extend_strategy: ClassVar[str] = "refit"  # D's spread scales the perturbations; the policy is kept
    test_params: ClassVar[dict[str, Any]] = {"policy": _probe_policy}

    def __init__(self, n_samples: int = 8, noise: float = 0.05,
                 axes: Sequence[int] | None = None, quantile: float = 0.99, seed: int = 0,
                 policy: Callable | None = None):
        super().__init__(quantile=quantile)
        self.n_samples, self.noise, self.axes = n_samples, noise, axes
        self.seed, self.policy = seed, policy

    def fit(self, X, y=None) -> ActionSpread:
        """Fit on the states `X` with the `policy` parameter (see `fit_history`)."""
        return self._fit_policy(X, self.policy)

    def fit_history(self, history, policy=None) -> ActionSpread:
        """Fit on the history's states with `policy` (the `policy` parameter if set)."""
        return self._fit_policy(history.states, self.policy if self.policy is not None else policy)

    def _fit_policy(self, X, policy) -> ActionSpread:
        if policy is None or not callable(policy):
            raise IODAError(f"action_spread needs the policy (obs -> action on a batch), got "
                            f"{policy!r}; ioda.build hands it over with policy=")
        X = self._check_history(X)
        n = check_int("n_samples", self.n_samples, low=2, owner=self)
        noise = check_float("noise", self.noise, low=0, low_open=True, owner=self)
        check_seed(self.seed, owner=self)
        self.policy_ = policy
        scale = X.std(axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        self.offsets_ = np.random.default_rng(self.seed).normal(size=(n, X.shape[1])) * noise * scale
        probe = np.asarray(policy(X[:1]), dtype=np.float64).reshape(1, -1)
        dim = probe.shape[1]
        self.axes_ = (np.arange(dim) if self.axes is None
                      else np.array(check_ints("axes", self.axes, low=0, high=dim - 1, min_len=1,
                                               distinct=True, owner=self)))
        return self._calibrate(X)

    def _score(self, X: np.ndarray) -> np.ndarray:
        n, m = len(X), len(self.offsets_)
        copies = (X[:, None, :] + self.offsets_[None]).reshape(n * m, -1)
        actions = np.asarray(self.policy_(copies), dtype=np.float64).reshape(n, m, -1)
        return actions[:, :, self.axes_].std(axis=1).mean(axis=1)


@hookimpl
def register_detectors():
    return [ActionSpread]
