"""A constant history, for every built-in metric and detector: a correct result or a clear error.

Two edge cases issue 24 left open: identical states with a query 1.2e-7 away (a spread
far below any variance), and a history constant at 2.2e-308 (float64's smallest normal
number, whose squares underflow). Each plugin either answers correctly (D's own state at
distance 0 and in distribution, a distinct state at its true distance) or raises an
`IODAError` that names the cause; never a silent 0, NaN or inf.
"""

import numpy as np
import pytest

import ioda
from ioda.plugins.metrics.mahalanobis import Mahalanobis

# (the constant value, a query's offset along axis 0)
CASES = {"1.2e-7 off a constant 1.0": (1.0, 1.2e-7),
         "1.2e-7 off a constant 0.0": (0.0, 1.2e-7),
         "2.2e-308 off a constant 2.2e-308": (2.2e-308, 2.2e-308)}


def built_in(kind):
    return sorted(name for name, cls in ioda.registry(kind).items()
                  if cls.__module__.startswith("ioda.plugins."))


def constant(value, dx):
    D = np.full((60, 3), value)
    off = D[:1].copy()
    off[0, 0] += dx
    return D, off


def policy(states):
    return np.tanh(states) + 0.5 * states


def critic(states, actions):
    return -np.square(actions).sum(axis=1)


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", built_in("metric"))
def test_metric_on_a_constant_history(name, case):
    value, dx = CASES[case]
    D, off = constant(value, dx)
    try:
        metric = ioda.create("metric", name, **({"epochs": 2} if name == "learned" else {})).fit(D)
    except ioda.IODAError as exc:  # a clear error: it names the metric and the magnitude
        assert name == "l2" and value < 1e-145, f"{name} refused an ordinary history: {exc}"
        assert "2.2e-308 in magnitude" in str(exc) and "underflow" in str(exc)
        return
    same = metric.distance(D[:2], D[2:4])
    np.testing.assert_array_equal(same, 0.0)
    got = metric.distance(off, D[:1])[0]
    assert np.isfinite(got) and got == metric.distance(D[:1], off)[0]
    if name in ("l1", "l2"):
        assert got == pytest.approx(dx, rel=1e-9)
    elif name == "mahalanobis":
        # Only the ridge weighs a constant history: reg times (1e-12 * max|s|)**2, or reg
        # times 1 for a history of zeros, so the distance is scale-free.
        top = np.abs(D).max()
        relative = dx / top / 1e-12 if top > 0 else dx  # 1e-12 * 2.2e-308 would be subnormal
        assert got == pytest.approx(relative / np.sqrt(1e-3), rel=1e-9)
    else:  # the learned metric: phi(s) may round to phi(s') at 2.2e-308, but never NaN
        assert got >= 0


def test_mahalanobis_on_a_constant_history_is_scale_free():
    """A constant history scaled by 1e-300: the same distances (the ridge follows |s|)."""
    D, off = constant(3.0, 3.0 * 4e-15)
    a = Mahalanobis().fit(D).distance(off, D[:1])
    b = Mahalanobis().fit(D * 1e-300).distance(off * 1e-300, D[:1] * 1e-300)
    np.testing.assert_allclose(b, a, rtol=1e-9)
    # W in the states' units would overflow (about 1e317): the embedding divides by c first
    assert not np.isfinite(Mahalanobis().fit(D * 1e-300).whitening_).all()


def test_l2_refuses_states_whose_squared_differences_underflow():
    with pytest.raises(ioda.IODAError, match=r"^l2: the history's states are at most 1e-150 in "
                                             r"magnitude, .* underflow float64"):
        ioda.create("metric", "l2").fit(np.full((4, 2), 1e-150))
    ioda.create("metric", "l2").fit(np.zeros((4, 2)))  # zeros are fine
    ioda.create("metric", "l2").fit(np.full((4, 2), 1e-140))


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", built_in("detector"))
def test_detector_on_a_constant_history(name, case):
    """Built the way a job builds it, with a policy and a critic for those that need them."""
    value, dx = CASES[case]
    D, off = constant(value, dx)
    params = {"critic": critic} if name == "value_gate" else {}
    try:
        step = ioda.build(ioda.History(D), name, "l1", "brute", detector_params=params,
                          policy=policy)
    except ioda.IODAError as exc:  # PyOD's KNN scores under ioda's l2, whose squares underflow
        assert value < 1e-145 and "underflow" in str(exc), f"{name} refused a constant D: {exc}"
        return
    detector = step.detector
    threshold = getattr(detector, "threshold_", None)
    assert threshold is None or np.isfinite(threshold)
    flags = detector.predict(np.concatenate([D[:1], off]))
    if name == "always":
        assert flags.all()
        return
    assert not flags[0], f"{name} flags D's own state"
    if name == "knn":  # a distance detector: any distinct state is off a constant D
        assert flags[1]
    if hasattr(detector, "score"):
        assert np.isfinite(detector.score(np.concatenate([D[:1], off]))).all()
