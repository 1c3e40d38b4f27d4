"""`value_gate`: substitute the imagined state only when the critic says it pays (IDA-style).

IDA (McMahan et al., NeurIPS 2024) lets a copilot intervene only when its action's
expected value beats the human's. Here the choice is between the policy's action at the
real state `s` and its action at the imagined state `s'` (the nearest state of D): a
state is flagged when the inner OOD detector flags it AND the policy's own SAC critic
rates the imagined action higher at the real state,

    Q(s, pi(s')) - Q(s, pi(s)) > margin.

The score is the inner detector's, lowered to its threshold where the critic declines;
the threshold, `quantile` and `decision_scores_` are the inner detector's (conformal
calibration calibrates the inner detector).

The catch, measured on the docs' "Runtime monitors" page: the gate consults the critic
exactly where the inner detector says `s` is out of distribution, where the critic was
trained no better than the actor was.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from ioda.core.base import Detector
from ioda.core.errors import IODAError
from ioda.core.hookspecs import hookimpl
from ioda.core.validation import as_states, check_float, check_str


def _probe_policy(states: np.ndarray) -> np.ndarray:
    """A policy for the conformance checks: its actions grow with |s|."""
    return states * np.abs(states)


def _probe_critic(states: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """A critic for the conformance checks: small actions are worth more."""
    return -np.square(actions).sum(axis=1)


class ValueGate(Detector):
    """Flag where the inner detector flags and the critic prefers the imagined state's action.

    Args:
        inner: the registered OOD detector whose flags are gated.
        inner_params: its parameters.
        critic: the policy's critic, `(states, actions) -> values`, or the path of an SB3
            SAC zip whose twin critic is read ([load_sac_critic][ioda.core.sac_critic.load_sac_critic]).
        margin: the value gain the imagined action must exceed.
        metric: the metric of the nearest-state search (IODA's projection's, L1 by default).
        quantile: the inner detector's `quantile` (when it takes one).
        policy: the `obs -> action` policy on a batch; None here, handed over by
            [ioda.build][ioda.core.build.build].
    """

    name: ClassVar[str] = "value_gate"
    needs_policy: ClassVar[bool] = True
    fits_history: ClassVar[bool] = True
    # Refitted on a grown D: the inner detector by its own fit, and the nearest-state
    # search over the grown D; the critic and the policy are kept.
    extend_strategy: ClassVar[str] = "refit"
    test_params: ClassVar[dict[str, Any]] = {"inner": "knn", "critic": _probe_critic,
                                             "policy": _probe_policy}

    def __init__(self, inner: str = "knn", inner_params: dict[str, Any] | None = None,
                 critic: Any = None, margin: float = 0.0, metric: str = "l1",
                 quantile: float = 0.99, policy: Callable | None = None):
        super().__init__(quantile=quantile)
        self.inner, self.inner_params, self.critic = inner, inner_params, critic
        self.margin, self.metric, self.policy = margin, metric, policy

    def fit(self, X, y=None) -> ValueGate:
        """Fit on the states `X` with the `policy` parameter (see `fit_history`)."""
        from ioda.core.history import History

        return self.fit_history(History(as_states(X, name="history", min_rows=2)))

    def fit_history(self, history, policy=None) -> ValueGate:
        """Fit the inner detector and the nearest-state search on `history`; read the critic."""
        from ioda.core.plugins import create

        policy = self.policy if self.policy is not None else policy
        if policy is None or not callable(policy):
            raise IODAError(f"value_gate needs the policy (obs -> action on a batch), got {policy!r}")
        X = self._check_history(history.states)
        check_float("margin", self.margin, owner=self)
        self.critic_ = self._critic()
        params = dict(self.inner_params or {})
        inner_cls = create("detector", check_str("inner", self.inner, owner=self), **params)
        if "quantile" in type(inner_cls).default_params() and "quantile" not in params:
            params["quantile"] = self.quantile
        inner = create("detector", self.inner, **params)
        if type(inner).fits_history or type(inner).needs_policy:
            inner.fit_history(history, policy)
        else:
            inner.fit(X)
        metric = create("metric", check_str("metric", self.metric, owner=self)).fit(X)
        self.inner_, self.policy_ = inner, policy
        self.states_ = X
        self.search_ = create("search", "brute" if metric.p is None else "kdtree").fit(X, metric)
        self._adopt_threshold()
        return self

    def _adopt_threshold(self) -> None:
        self.threshold_ = float(self.inner_.threshold_)
        self.decision_scores_ = np.asarray(self.inner_.decision_scores_, dtype=np.float64)

    def _critic(self) -> Callable:
        if callable(self.critic):
            return self.critic
        if isinstance(self.critic, str) and self.critic:
            from ioda.core.sac_critic import load_sac_critic

            return load_sac_critic(self.critic)
        raise IODAError(f"value_gate needs critic: a callable (states, actions) -> values or an "
                        f"SB3 SAC zip's path, got {self.critic!r}")

    def gain(self, X) -> np.ndarray:
        """`Q(s, pi(s')) - Q(s, pi(s))` for states `X`, `s'` each one's nearest state of D."""
        X = as_states(X, self.dim_)
        _, index = self.search_.query(X, 1)
        imagined = self.states_[index[:, 0]]
        real_action = np.asarray(self.policy_(X), dtype=np.float64).reshape(len(X), -1)
        imagined_action = np.asarray(self.policy_(imagined), dtype=np.float64).reshape(len(X), -1)
        return (np.asarray(self.critic_(X, imagined_action), dtype=np.float64)
                - np.asarray(self.critic_(X, real_action), dtype=np.float64))

    def _score(self, X: np.ndarray) -> np.ndarray:
        inner = np.asarray(self.inner_.score(X), dtype=np.float64)
        declined = self.gain(X) <= self.margin
        return np.where(declined, np.minimum(inner, self.threshold_), inner)

    def calibrate(self, held_out, calibration) -> ValueGate:
        """Calibrate the inner detector on `held_out` and take its threshold."""
        self.inner_.calibrate(held_out, calibration)
        self._adopt_threshold()
        self.calibration_ = dict(self.inner_.calibration_)
        return self


@hookimpl
def register_detectors():
    return [ValueGate]
