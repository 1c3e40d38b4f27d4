"""The built-in metrics' refusals, word for word: the metric, the parameter, the bad value and
what is accepted."""

import re

import numpy as np
import pytest

import ioda
from ioda.plugins.metrics.lp import L1, L2
from ioda.plugins.metrics.mahalanobis import Mahalanobis

D = np.column_stack([np.random.default_rng(0).normal(size=50), np.full(50, 3.0)])  # a constant axis


def refused(call, message):
    with pytest.raises(ioda.IODAError, match=f"^{re.escape(message)}$"):
        call()


@pytest.mark.parametrize("reg, shown", [(-1.0, "-1.0 (float)"), (float("nan"), "nan (float)"),
                                        (True, "True (bool)"), ("0.1", "'0.1' (str)")])
def test_mahalanobis_names_a_bad_reg(reg, shown):
    refused(lambda: Mahalanobis(reg=reg).fit(D),
            f"mahalanobis: reg must be a finite number >= 0, got {shown}")


def test_mahalanobis_without_a_ridge_on_a_constant_axis_says_to_use_one():
    refused(lambda: Mahalanobis(reg=0.0).fit(D), "mahalanobis: the covariance of the history is "
            "singular (Matrix is not positive definite); use reg > 0")
    tiny = Mahalanobis(reg=1e-300).fit(D)  # a ridge however small: the constant axis weighs hugely
    assert tiny.distance(D[:1], D[:1] + [0.0, 1e-6])[0] > 1e100


@pytest.mark.parametrize("cls", [L1, L2])
@pytest.mark.parametrize("axes, shown", [([2], "[2]"), ([], "[]"), ([0, 0], "[0, 0]"),
                                         ([0.5], "[0.5]"), ("0", "'0'"), ([True], "[True]")])
def test_lp_names_bad_axes_and_the_accepted_range(cls, axes, shown):
    refused(lambda: cls(axes=axes).fit(D),
            f"{cls.name}: axes must be a list of at least 1 distinct integers in [0, 1], got {shown}")


def test_lp_keeps_only_the_chosen_axes():
    a, b = np.array([[1.0, 2.0, 3.0]]), np.array([[4.0, 6.0, 3.5]])
    X = np.random.default_rng(1).normal(size=(20, 3))
    assert L1(axes=[1, 2]).fit(X).distance(a, b)[0] == pytest.approx(4.5)
    assert L2(axes=[0]).fit(X).distance(a, b)[0] == pytest.approx(3.0)
    assert L2().fit(X).distance(a, b)[0] == pytest.approx(np.sqrt(9 + 16 + 0.25))
