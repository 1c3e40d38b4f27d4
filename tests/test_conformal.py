"""Conformal calibration of any detector's threshold: the bound, the split, time-varying bands."""

import math

import numpy as np
import pytest

import ioda
from ioda.core.base import Detector
from ioda.core.calibration import Calibration, conformal_threshold, min_calibration, split_episodes


def gaussian_history(episodes: int, steps: int, dim: int = 2, seed: int = 0) -> ioda.History:
    rng = np.random.default_rng(seed)
    return ioda.History(rng.normal(size=(episodes * steps, dim)), np.repeat(np.arange(episodes), steps))


class Memoriser(Detector):
    """A third party's detector: distance to the nearest state it was fitted on.

    Its scores of D itself are all 0, so today's in-sample quantile puts the threshold at
    0 and flags almost every fresh in-distribution state; it knows nothing of calibration.
    """

    name = "memoriser_test_only"

    def _fit(self, X):
        self.X_ = X

    def _score(self, X):
        return np.abs(X[:, None, :] - self.X_[None]).sum(-1).min(1)


# -- the finite-sample bound -------------------------------------------------------------


def test_threshold_is_the_corrected_order_statistic():
    assert conformal_threshold(np.arange(1, 20), 0.1) == 18.0  # ceil(20 * 0.9) = 18th of 19
    assert conformal_threshold(np.arange(1, 11), 0.1) == 10.0  # not the 9th, nor np.quantile's 9.1
    assert conformal_threshold(np.arange(1, 100), 0.01) == 99.0  # n = 99: the largest
    assert [min_calibration(a) for a in (0.1, 0.05, 0.01)] == [9, 19, 99]


def test_too_few_scores_are_refused_naming_how_many_are_needed():
    with pytest.raises(ioda.IODAError, match="at least 19 calibration scores, got 18"):
        conformal_threshold(np.arange(18), 0.05)


@pytest.mark.parametrize("alpha", [0.01, 0.05, 0.1])
def test_false_alarm_rate_within_the_conformal_bound(alpha):
    """Over many calibration draws, the mean false-alarm rate on fresh scores lies in
    [alpha - 1/(n+1), alpha] (split conformal's bound), up to 4 standard errors.

    n is one more than the fewest scores alpha needs: there the correction decides (the
    uncorrected rank ceil(n (1 - alpha)) is one lower, and its rate above alpha)."""
    rng = np.random.default_rng(1)
    n, fresh, draws = min_calibration(alpha) + 1, 500, 2000
    rates = []
    for _ in range(draws):
        threshold = conformal_threshold(rng.gamma(2.0, size=n), alpha)
        rates.append(np.mean(rng.gamma(2.0, size=fresh) > threshold))
    mean, se = np.mean(rates), np.std(rates) / math.sqrt(draws)
    k = math.ceil((n + 1) * (1 - alpha))
    exact = 1 - k / (n + 1)  # the expected rate without ties
    assert alpha - 1 / (n + 1) - 4 * se <= mean <= alpha + 4 * se
    assert abs(mean - exact) <= 4 * se


def test_a_third_party_detector_is_calibrated_without_changing_its_code():
    D, fresh = gaussian_history(40, 25, seed=2), gaussian_history(40, 25, seed=3).states
    plain = Memoriser().fit(D.states)
    assert plain.predict(fresh).mean() > 0.9  # the in-sample quantile: everything is flagged
    fit_on, held_out = split_episodes(D, Calibration("conformal", alpha=0.1, holdout=0.5))
    det = Memoriser().fit(fit_on.states).calibrate(held_out, Calibration("conformal", alpha=0.1))
    assert det.predict(fresh).mean() <= 0.1 + 0.04
    assert det.calibration_["n_scores"] == len(held_out) and det.calibration_["n_episodes"] == 20


# -- through ioda.build -------------------------------------------------------------------


@pytest.mark.parametrize("detector, params", [("knn", {}), ("iforest", {"n_estimators": 20})])
def test_build_holds_the_false_alarm_rate_on_fresh_episodes(detector, params):
    D, fresh = gaussian_history(50, 40, seed=4), gaussian_history(50, 40, seed=5).states
    step = ioda.build(D, detector, "l1", "kdtree", detector_params=params,
                      calibration={"method": "conformal", "alpha": 0.05, "holdout": 0.4})
    assert step.imagine(fresh)[1].mean() <= 0.05 + 0.03
    assert step.provenance["calibration"]["method"] == "conformal"
    assert step.provenance["detector_shares_search"] is False  # knn fitted on its own index


def test_default_calibration_is_the_quantile_of_d_bit_for_bit():
    D = gaussian_history(10, 30, seed=6)
    a = ioda.build(D, "iforest", "l1", "kdtree")
    b = ioda.build(D, "iforest", "l1", "kdtree", calibration={"method": "quantile"})
    assert a.detector.threshold_ == b.detector.threshold_ == float(
        np.quantile(a.detector.score(D.states), 0.99))
    assert a.provenance["calibration"] == {"method": "quantile"}


def test_held_out_episodes_are_not_fitted_on():
    D = gaussian_history(10, 30, seed=7)
    fit_on, held_out = split_episodes(D, Calibration("conformal", holdout=0.3, seed=1))
    assert set(np.unique(held_out.episode_ids)).isdisjoint(np.unique(fit_on.episode_ids))
    assert held_out.n_episodes == 3 and len(fit_on) + len(held_out) == len(D)
    step = ioda.build(D, "knn", "l1", "kdtree", calibration={"method": "conformal", "holdout": 0.3,
                                                              "seed": 1, "alpha": 0.1})
    assert len(step.detector.search_.query(D.states[:1], 1)[0]) == 1
    assert step.detector.search_.n_ == len(fit_on)  # the projection's search still holds all D
    assert step.search.n_ == len(D)


def test_a_baseline_keeps_its_threshold():
    D = gaussian_history(10, 30)
    step = ioda.build(D, "always", "l1", "kdtree", calibration={"method": "conformal", "alpha": 0.1})
    assert step.imagine(D.states[:5])[1].all()


def test_episode_unit_bounds_episodes_flagged_and_needs_enough_of_them():
    with pytest.raises(ioda.IODAError, match="needs 9 held-out episodes"):
        split_episodes(gaussian_history(20, 10), Calibration("conformal", alpha=0.1, unit="episode"))
    D = gaussian_history(60, 20, seed=8)
    step = ioda.build(D, "knn", "l1", "kdtree", calibration={
        "method": "conformal", "alpha": 0.1, "unit": "episode", "holdout": 0.5})
    fresh = gaussian_history(200, 20, seed=9)
    flagged = [step.imagine(fresh.states[fresh.episode_rows(e)])[1].any() for e in range(200)]
    assert np.mean(flagged) <= 0.1 + 0.07


@pytest.mark.parametrize("bad, match", [
    ({"method": "split"}, "calibration method 'split' is unknown; accepted: quantile, conformal"),
    ({"alpha": 1.5}, "alpha"), ({"unit": "episode", "bin_steps": 5}, "bin_steps needs unit='step'"),
    ({"alhpa": 0.1}, r"no field\(s\) \['alhpa'\]"),
])
def test_bad_calibrations_are_refused_by_name(bad, match):
    with pytest.raises(ioda.IODAError, match=match):
        Calibration.of(bad)


# -- time-varying thresholds (FAIL-Detect) --------------------------------------------------


def test_time_varying_thresholds_follow_the_time_since_reset():
    """Scores spread more as an episode goes on: late steps get a higher threshold."""
    rng = np.random.default_rng(10)
    episodes, steps = 60, 40
    spread = np.tile(1 + np.arange(steps) / 4, episodes)[:, None]
    D = ioda.History(rng.normal(size=(episodes * steps, 2)) * spread, np.repeat(np.arange(episodes), steps))
    step = ioda.build(D, "knn", "l1", "kdtree", calibration={
        "method": "conformal", "alpha": 0.1, "holdout": 0.5, "bin_steps": 10})
    bands = step.detector.time_thresholds_
    assert len(bands) == 4 and np.all(np.diff(bands) > 0)
    candidates = np.column_stack([np.linspace(0, 40, 801), np.zeros(801)])
    scores = step.detector.score(candidates)
    middle = (bands[0] + bands[3]) / 2
    state = candidates[np.argmin(np.abs(scores - middle))]  # scores between the bands
    assert bands[0] < step.detector.score(state)[0] <= bands[3]
    step.reset()
    early = step.imagine(state)[1][0]
    for _ in range(35):
        step.imagine(np.zeros(2))
    late = step.imagine(state)[1][0]
    step.reset()
    assert early and not late and step.imagine(state)[1][0]


def test_the_cache_keeps_a_detector_fitted_on_all_of_d_apart_from_one_fitted_on_part(tmp_path):
    from ioda.core.cache import ArtefactCache

    D, cache = gaussian_history(10, 20, seed=11), ArtefactCache(tmp_path)
    params = {"epochs": 2, "hidden_dims": (8,), "progress": False}
    conformal = {"method": "conformal", "alpha": 0.1}
    ioda.build(D, "deep_svdd", "l1", "kdtree", detector_params=params, cache=cache)
    first = ioda.build(D, "deep_svdd", "l1", "kdtree", detector_params=params, cache=cache,
                       calibration=conformal)
    again = ioda.build(D, "deep_svdd", "l1", "kdtree", detector_params=params, cache=cache,
                       calibration=conformal)
    assert "detector" not in first.provenance["cache_hits"]
    assert "detector" in again.provenance["cache_hits"]
    assert again.detector.threshold_ == first.detector.threshold_


BUILT_IN = sorted(name for name, cls in ioda.registry("detector").items()
                  if cls.__module__.startswith("ioda.plugins."))


@pytest.mark.parametrize("name", BUILT_IN)
def test_every_built_in_detector_can_be_calibrated_conformally(name):
    from ioda.core.synthetic import trajectories

    cls = ioda.get_plugin("detector", name)
    D = trajectories(600, 3, steps=30, seed=12)
    step = ioda.build(D, name, "l1", "kdtree", detector_params=dict(cls.test_params),
                      calibration={"method": "conformal", "alpha": 0.1})
    det = step.detector
    assert np.isfinite(det.threshold_)
    if cls.baseline:
        assert not hasattr(det, "calibration_")
    else:
        assert det.calibration_["n_episodes"] == 4 and det.calibration_["alpha"] == 0.1
