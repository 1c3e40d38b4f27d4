"""Tests that kill the mutants mutmut finds in the IODA step, the controller, the cache keys,
the pour error and the statistics (`tools/mutation.py`; docs/safety.md, "Mutation testing").

Each test names the kind of change it tells apart; its inputs are chosen so that the
original and the changed code give different answers.
"""

import logging
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import ioda
from ioda.core.cache import ArtefactCache, artefact_key, fingerprint, key_params
from ioda.core.synthetic import far_states, trajectories
from ioda.report.stats import compare, correlation, jzs_bayes_factor, mean_ci

# -- the statistics ----------------------------------------------------------------------


@pytest.mark.parametrize(("nx", "ny"), [(1, None), (1, 1)])
def test_a_bayes_factor_without_degrees_of_freedom_is_refused(nx, ny):
    """Mutations: `df < 1` as `df <= 1` or `df < 2` (the edge cases below must pass)."""
    with pytest.raises(ioda.IODAError, match="at least 1 degree of freedom, got nx=1"):
        jzs_bayes_factor(1.0, nx, ny)


@pytest.mark.parametrize(("nx", "ny"), [(2, None), (2, 1)])
def test_a_bayes_factor_with_one_degree_of_freedom_is_computed(nx, ny):
    bf = jzs_bayes_factor(2.0, nx, ny)
    assert math.isfinite(bf) and bf > 0


def test_the_one_sample_bayes_factor_uses_n_and_n_minus_1():
    """Mutations of `n, df = nx, nx - 1`: the two-sample formula with an equal n_eff differs."""
    one = jzs_bayes_factor(2.5, 12)
    assert one != pytest.approx(jzs_bayes_factor(2.5, 24, 24), rel=1e-3)  # n_eff 12, df 46
    assert one != pytest.approx(jzs_bayes_factor(2.5, 13), rel=1e-3)
    assert jzs_bayes_factor(2.5, 12) < jzs_bayes_factor(2.5, 30)  # more data, same t


def test_compare_drops_nans_and_reports_means_and_counts():
    """Mutations: keeping the NaNs instead of dropping them, swapped or miscounted fields."""
    c = compare([1.0, np.nan, 2.0, 4.0], [5.0, 6.0, np.nan, 9.0, 10.0])
    ref = stats.ttest_ind([1.0, 2.0, 4.0], [5.0, 6.0, 9.0, 10.0])
    assert (c.n_a, c.n_b) == (3, 4)
    assert c.mean_a == pytest.approx(7 / 3) and c.mean_b == pytest.approx(7.5)
    assert c.t == pytest.approx(ref.statistic) and c.t < 0 and c.p == pytest.approx(ref.pvalue)
    assert c.bf10 == pytest.approx(jzs_bayes_factor(ref.statistic, 3, 4))


@pytest.mark.parametrize(("a", "b"), [([1.0], [1.0, 2.0, 3.0]), ([1.0, 2.0, 3.0], [np.nan, 4.0])])
def test_compare_needs_two_trials_per_group(a, b):
    """Mutations: `or` as `and`, `< 2` as `< 1`."""
    c = compare(a, b)
    assert math.isnan(c.t) and math.isnan(c.p) and math.isnan(c.bf10)
    assert c.mean_a == pytest.approx(np.nanmean(a)) and (c.n_a, c.n_b) == (
        np.count_nonzero(~np.isnan(a)), np.count_nonzero(~np.isnan(b)))


def test_compare_with_two_trials_per_group_is_a_test():
    """Mutation: `< 2` as `<= 2` or `< 3`."""
    c = compare([1.0, 2.0], [3.0, 5.0])
    assert c.t == pytest.approx(stats.ttest_ind([1.0, 2.0], [3.0, 5.0]).statistic)


def test_one_constant_group_is_an_ordinary_test():
    """Mutation: `ptp(a) == 0 and ptp(b) == 0` as `or`."""
    c = compare([2.0, 2.0, 2.0], [1.0, 3.0, 4.0])
    assert math.isfinite(c.t) and c.t == pytest.approx(stats.ttest_ind([2, 2, 2], [1, 3, 4]).statistic)
    assert 0 < c.p < 1


def test_two_constant_groups_keep_the_sign_and_the_group_sizes():
    """Mutations: the sign of the infinite t, the means or counts of the constant case."""
    c = compare([1.0, 1.0], [3.0, 3.0, 3.0])
    assert c.t == -math.inf and c.p == 0.0 and c.bf10 == math.inf
    assert (c.mean_a, c.mean_b, c.n_a, c.n_b) == (1.0, 3.0, 2, 3)
    equal = compare([2.0, 2.0], [2.0, 2.0, 2.0])
    assert (equal.mean_a, equal.mean_b, equal.n_a, equal.n_b) == (2.0, 2.0, 2, 3)


def test_compare_of_empty_groups_warns_of_nothing():
    """Mutation: the mean of an empty group taken anyway (NaN too, but numpy warns)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = compare([], [np.nan])
    assert math.isnan(c.mean_a) and math.isnan(c.mean_b) and (c.n_a, c.n_b) == (0, 0)


def test_equal_constant_groups_have_no_bayes_factor():
    c = compare([2.0, 2.0], [2.0, 2.0, 2.0])
    assert math.isnan(c.t) and math.isnan(c.p) and math.isnan(c.bf10)


def test_success_flags_and_missing_values_are_numbers_and_nans():
    """Mutations: `np.asarray(..., dtype=float)` without the dtype. A results column of
    booleans (success) is 0/1; None (a missing value) is NaN and dropped."""
    flags = compare([True, False, True, True], [False, False, True, False])
    numbers = compare([1, 0, 1, 1], [0, 0, 1, 0])
    assert (flags.t, flags.p, flags.mean_a) == (numbers.t, numbers.p, 0.75)
    missing = compare([1.0, None, 3.0], [2.0, 5.0, None, 7.0])
    assert (missing.n_a, missing.n_b) == (2, 3)
    assert missing.t == pytest.approx(stats.ttest_ind([1.0, 3.0], [2.0, 5.0, 7.0]).statistic)
    assert mean_ci([True, None, False, True])[0] == pytest.approx(2 / 3)
    r, _, n = correlation([True, False, True, None], [1.0, 0.0, 0.5, 2.0])
    assert n == 3 and r == pytest.approx(stats.pearsonr([1, 0, 1], [1.0, 0.0, 0.5]).statistic)
    r, _, n = correlation([1.0, 0.0, 0.5, 2.0], [True, False, True, None])
    assert n == 3 and r == pytest.approx(stats.pearsonr([1.0, 0.0, 0.5], [1, 0, 1]).statistic)


def test_groups_too_close_for_a_finite_t_have_no_bayes_factor():
    """Mutation: the Bayes factor computed for an infinite t (it divides 0 by 0)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        c = compare([0.0, 1e-300], [1.0, 1.0])  # the variance underflows to 0
    assert c.t == -math.inf and math.isnan(c.bf10)


@pytest.mark.parametrize("confidence", [0.9, 0.99])
def test_mean_ci_at_other_confidences(confidence):
    """Mutations of `(1 + confidence) / 2`, `ddof=1`, `len - 1` and `sqrt(len)`."""
    x = np.array([2.0, 3.0, 7.0, 1.0, 4.0, 9.0])
    mean, half = mean_ci(list(x) + [np.nan], confidence)
    expected = stats.t.ppf(0.5 + confidence / 2, 5) * x.std(ddof=1) / math.sqrt(6)
    assert mean == pytest.approx(x.mean()) and half == pytest.approx(expected, rel=1e-12)
    assert half > 0


def test_mean_ci_of_two_values():
    """Mutation: `len(x) == 1` as `== 2`."""
    mean, half = mean_ci([1.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(stats.t.ppf(0.975, 1) * math.sqrt(2) / math.sqrt(2))


def test_mean_ci_of_no_and_one_value():
    assert all(math.isnan(v) for v in mean_ci([np.nan]))
    mean, half = mean_ci([np.nan, 4.0])
    assert mean == 4.0 and math.isnan(half)


def test_correlation_drops_a_pair_with_a_nan_on_either_side():
    """Mutations: `|` as `&` in the NaN mask, `< 3` as `<= 3`."""
    x = [1.0, 2.0, np.nan, 4.0, 5.0]
    y = [2.0, 1.0, 3.0, np.nan, 7.0]
    r, p, n = correlation(x, y)
    ref = stats.pearsonr([1.0, 2.0, 5.0], [2.0, 1.0, 7.0])
    assert n == 3 and r == pytest.approx(ref.statistic) and p == pytest.approx(ref.pvalue)


def test_correlation_needs_three_pairs_and_spread_on_both_sides():
    """Mutations: `ptp(x) == 0 or ptp(y) == 0` as `and`, `== 0` as `== 1`, `< 3` as `< 2`.
    scipy would return NaN for a constant side too, but with a warning: none is raised."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for x, y in (([1.0, 2.0, 3.0], [5.0, 5.0, 5.0]), ([5.0, 5.0, 5.0], [1.0, 2.0, 3.0])):
            r, p, n = correlation(x, y)
            assert math.isnan(r) and math.isnan(p) and n == 3
        r, p, n = correlation([1.0, 2.0], [3.0, 1.0])
        assert math.isnan(r) and n == 2
        r, _, _ = correlation([0.0, 0.5, 1.0], [0.0, 2.0, 1.0])  # a spread of exactly 1
        assert r == pytest.approx(0.5)


# -- the pour error ----------------------------------------------------------------------


def test_the_pour_error_is_the_total_deficit_below_the_target():
    """Mutations: `max` as `min`, the 0 floor, the sign, the default target (68 g)."""
    from ioda.tasks.pour.env import pour_error
    from ioda.tasks.pour.model import BIN_TARGET_G

    assert BIN_TARGET_G == 68.0
    assert pour_error([70, 68, 60, 0, 67.5]) == pytest.approx(8 + 68 + 0.5)
    assert pour_error([70, 68, 60, 0, 67.5], target_g=10.0) == pytest.approx(10.0)
    assert pour_error([100, 200]) == 0.0  # spilling over is not a deficit
    assert pour_error(np.array([67, 66], dtype=np.int64)) == 3.0  # integer grams
    # Unsigned grams from a scale: without the float cast 68 - 70 would wrap to 254.
    assert pour_error(np.array([70, 60], dtype=np.uint8), target_g=68) == 8.0
    assert isinstance(pour_error([1, 2]), float)


# -- the cache keys ----------------------------------------------------------------------


def test_the_cache_key_covers_kind_name_params_and_parents():
    """Mutations that drop one part of the key, or the version, or reorder it."""
    base = artefact_key("search", "faiss", {"m": 32}, "h1", "metric1")
    assert base == artefact_key("search", "faiss", {"m": 32}, "h1", "metric1")
    others = [artefact_key("detector", "faiss", {"m": 32}, "h1", "metric1"),
              artefact_key("search", "kdtree", {"m": 32}, "h1", "metric1"),
              artefact_key("search", "faiss", {"m": 16}, "h1", "metric1"),
              artefact_key("search", "faiss", {"m": 32}, "h2", "metric1"),
              artefact_key("search", "faiss", {"m": 32}, "h1", "metric2"),
              artefact_key("search", "faiss", {"m": 32}, "metric1", "h1"),
              artefact_key("search", "faiss", {"m": 32}, "h1")]
    assert len({base, *others}) == len(others) + 1
    assert len(base) == 64 and int(base, 16) >= 0


def test_the_history_fingerprint_covers_states_shape_and_episodes():
    h = trajectories(200, 2, seed=0)
    same = ioda.History(h.states.copy(), h.episode_ids.copy())
    moved = ioda.History(h.states + np.eye(1, 2) * 1e-12 * (np.arange(200) == 7)[:, None],
                         h.episode_ids)
    relabelled = ioda.History(h.states, np.where(np.arange(200) == 150, 7, h.episode_ids))
    reshaped = ioda.History(h.states.reshape(100, 4), np.repeat(np.arange(2), 50))
    prints = {fingerprint(x) for x in (moved, relabelled, reshaped)}
    assert fingerprint(h) == fingerprint(same) and fingerprint(h) not in prints and len(prints) == 3


def test_the_fingerprint_covers_the_shape_where_bytes_alone_collide():
    """Mutation: leaving the shape out. (200, 2) states and (300, 1) states whose episode ids
    carry the rest of the first history's bytes hash the same stream without it."""
    h = trajectories(200, 2, seed=0)
    flat = h.states.ravel()
    ids = np.concatenate([flat[300:].view(np.int64), h.episode_ids])
    twin = ioda.History(flat[:300].reshape(300, 1), ids)
    stream = np.concatenate([twin.states.ravel(), twin.episode_ids.view(np.float64)])
    assert stream.tobytes() == h.states.tobytes() + h.episode_ids.tobytes()
    assert fingerprint(twin) != fingerprint(h)


def test_the_key_does_not_depend_on_parameter_order_and_takes_numpy_values():
    """Mutations: `sort_keys=True` and `default=str` dropped."""
    assert artefact_key("metric", "l1", {"a": 1, "b": 2}) == artefact_key("metric", "l1", {"b": 2, "a": 1})
    key = artefact_key("search", "faiss", {"m": np.int64(32), "path": Path("x")}, "h")
    assert key != artefact_key("search", "faiss", {"m": np.int64(16), "path": Path("x")}, "h")


def test_key_params_leave_out_only_the_cosmetic_ones():
    det = ioda.create("detector", "deep_svdd", epochs=3, progress=True)
    params = key_params(det)
    assert "progress" not in params and params["epochs"] == 3
    assert set(params) == set(det.get_params(deep=False)) - {"progress"}
    assert key_params(ioda.create("search", "faiss")) == ioda.create("search", "faiss").get_params()


def test_the_cache_path_names_kind_plugin_and_key(tmp_path):
    cache = ArtefactCache(tmp_path)
    key = "ab" * 32
    assert cache.path("search", "faiss", key) == tmp_path / "search" / f"faiss-{key[:24]}.npz"
    assert cache.root == tmp_path


def test_an_uncacheable_plugin_is_fitted_every_time_and_never_written(tmp_path):
    cache = ArtefactCache(tmp_path)
    det = ioda.create("detector", "iforest")
    calls = []
    result, hit = cache.get_or_fit("detector", det, "k" * 64, lambda: calls.append(1) or "fitted",
                                   lambda p: "loaded")
    assert (result, hit, calls) == ("fitted", False, [1]) and not any(tmp_path.iterdir())


def test_an_entry_another_job_evicted_first_is_refitted(tmp_path, caplog):
    """Mutation: `unlink(missing_ok=True)` as False: two jobs meeting one bad entry."""
    cache = ArtefactCache(tmp_path)
    det = ioda.create("detector", "deep_svdd", epochs=1)
    path = cache.path("detector", det.name, "e" * 64)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"truncated")
    history = trajectories(200, 2, seed=0)

    def load_after_another_job_removed_it(p):
        p.unlink()
        raise ioda.IODAError(f"{p.name} is not a readable Deep SVDD file")

    with caplog.at_level(logging.WARNING, logger="ioda.cache"):
        fitted, hit = cache.get_or_fit("detector", det, "e" * 64, lambda: det.fit(history.states),
                                       load_after_another_job_removed_it)
    assert not hit and path.is_file() and fitted.threshold_ > 0
    assert caplog.messages == [f"cache entry {path} refused, refitting it: {path.name} is not a "
                               "readable Deep SVDD file"]


def test_a_hit_is_loaded_from_the_entry_and_a_miss_is_saved_there(tmp_path, caplog):
    history = trajectories(300, 2, seed=0)
    cache = ArtefactCache(tmp_path)
    det = ioda.create("detector", "deep_svdd", epochs=1)
    key = artefact_key("detector", det.name, key_params(det), fingerprint(history))
    loaded = []
    with caplog.at_level(logging.INFO, logger="ioda.cache"):
        fitted, hit = cache.get_or_fit("detector", det, key, lambda: det.fit(history.states),
                                       lambda p: loaded.append(p) or type(det).load(p))
    path = cache.path("detector", det.name, key)
    assert not hit and path.is_file() and loaded == []
    assert caplog.messages == [f"cache write: detector deep_svdd ({path.name})"]
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="ioda.cache"):
        again, hit = cache.get_or_fit("detector", det, key, lambda: pytest.fail("refitted a hit"),
                                      lambda p: loaded.append(p) or type(det).load(p))
    assert hit and loaded == [path] and again is not fitted
    assert caplog.messages == [f"cache hit: detector deep_svdd ({path.name})"]
    np.testing.assert_array_equal(again.score(history.states[:9]), fitted.score(history.states[:9]))


# -- the controller ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def step():
    return ioda.build(trajectories(1000, 2, seed=0), detector="knn", metric="l1", search="kdtree")


def _echo(obs):
    return np.asarray(obs[:2], dtype=np.float64)


def test_the_rl_info_is_the_documented_defaults():
    """Mutations of each default: ood, score, policy_obs, distance, index, stopped, seconds."""
    obs = np.array([9.0, 7.0])
    action, info = ioda.Controller(_echo, ioda.Partition([0], 2), "rl").act(obs, [0.5])
    assert info.keys() == {"ood", "score", "policy_obs", "distance", "index", "stopped", "ioda_seconds"}
    assert info["ood"] is False and info["score"] is None and info["policy_obs"] is obs
    assert info["distance"] == 0.0 and info["index"] == -1 and info["stopped"] is False
    assert info["ioda_seconds"] == 0.0
    np.testing.assert_array_equal(action, [0.5, 7.0])


def test_the_ioda_info_reports_the_step(step):
    ctrl = ioda.Controller(_echo, ioda.Partition([0], 2), "ioda", ioda=step)
    far = far_states(step.history, 1, seed=1)[0]
    before = time.perf_counter()
    action, info = ctrl.act(far, [0.25])
    elapsed = time.perf_counter() - before
    _, _, expected = step.imagine(far)
    assert info["ood"] is True and info["stopped"] is False
    assert info["score"] == pytest.approx(float(expected["score"][0]))
    assert info["distance"] == pytest.approx(float(expected["distance"][0])) and info["distance"] > 0
    assert info["index"] == int(expected["index"][0]) and isinstance(info["index"], int)
    assert 0 < info["ioda_seconds"] <= elapsed
    np.testing.assert_array_equal(info["policy_obs"], step.history.states[info["index"]])
    np.testing.assert_array_equal(action, [0.25, step.history.states[info["index"]][1]])


def test_a_familiar_state_keeps_its_score_and_defaults(step):
    ctrl = ioda.Controller(_echo, ioda.Partition([0], 2), "ioda", ioda=step)
    s = step.history.states[500] + 1e-4
    _, info = ctrl.act(s, [0.0])
    assert info["ood"] is False and info["distance"] == 0.0 and info["index"] == -1
    assert info["score"] == pytest.approx(float(step.imagine(s)[2]["score"][0]))
    assert info["policy_obs"] is not None and np.array_equal(info["policy_obs"], s)


def test_a_float32_observation_is_imagined_as_float32(step):
    """Mutation: `dtype.kind == "f"` as `!=`: a float32 observation would become float64."""
    seen = []
    ctrl = ioda.Controller(lambda o: seen.append(o) or np.zeros(2), ioda.Partition([0], 2), "ioda",
                           ioda=step)
    far = far_states(step.history, 1, seed=2)[0].astype(np.float32)
    _, info = ctrl.act(far, [0.0])
    assert info["ood"] and seen[0].dtype == np.float32


def test_stop_needs_the_stop_condition_to_hold():
    """Mutation: `condition == "stop" and failure(obs)` as `or`."""
    ctrl = ioda.Controller(_echo, ioda.Partition([0], 2), "rl", failure=lambda o: True)
    action, info = ctrl.act(np.array([1.0, 2.0]), [0.5])
    assert info["stopped"] is False
    np.testing.assert_array_equal(action, [0.5, 2.0])


def test_stop_zeroes_only_the_robot_axes():
    ctrl = ioda.Controller(lambda o: np.array([4.0, 3.0, -2.0]), ioda.Partition([1], 3), "stop",
                           failure=lambda o: True)
    action, info = ctrl.act(np.zeros(3), [0.7])
    assert info["stopped"] is True
    np.testing.assert_array_equal(action, [0.0, 0.7, 0.0])


@pytest.mark.parametrize("output", [np.array([True, False]), np.array(["0.5", "1"])])
def test_a_bool_or_string_policy_output_is_refused_not_coerced(output):
    """Mutation: `dtype=np.float64` dropped survives, because the cast is itself a coercion
    (True -> 1.0, "0.5" -> 0.5) of what compose would refuse, naming the policy."""
    ctrl = ioda.Controller(lambda obs: output, ioda.Partition([0], 2), "rl")
    with pytest.raises(ioda.IODAError, match=r"robot_action \(the policy's output\) must be numeric"):
        ctrl.act(np.zeros(2), [0.0])


class _Counting(ioda.EpisodePredicate):
    def __init__(self):
        self.resets = 0

    def reset(self):
        self.resets += 1

    def __call__(self, obs):
        return False


def test_reset_resets_an_episode_predicate_only():
    predicate = _Counting()
    ctrl = ioda.Controller(_echo, ioda.Partition([0], 2), "stop", failure=predicate)
    ctrl.reset()
    ctrl.reset()
    assert predicate.resets == 2
    ioda.Controller(_echo, ioda.Partition([0], 2), "stop", failure=lambda o: False).reset()


def test_an_episode_predicate_must_say_when_the_task_fails():
    with pytest.raises(NotImplementedError):
        ioda.EpisodePredicate()(np.zeros(2))
    assert ioda.EpisodePredicate().reset() is None


@pytest.mark.parametrize(("condition", "extra", "message"), [
    ("ioda", {}, "condition 'ioda' needs an IODA step \\(ioda=...\\)"),
    ("stop", {}, r"condition 'stop' needs a failure predicate \(failure=obs -> bool\)"),
    ("pause", {}, "unknown condition 'pause'; available: rl, stop, ioda"),
])
def test_the_controller_names_what_a_condition_needs(condition, extra, message):
    with pytest.raises(ioda.IODAError, match=f"^{message}$"):
        ioda.Controller(_echo, ioda.Partition([0], 2), condition, **extra)


def test_the_controller_keeps_its_parts(step):
    failure = _Counting()
    partition = ioda.Partition([0], 2)
    ctrl = ioda.Controller(_echo, partition, "ioda", ioda=step, failure=failure)
    assert (ctrl.policy, ctrl.partition, ctrl.condition, ctrl.ioda, ctrl.failure) == (
        _echo, partition, "ioda", step, failure)
    with pytest.raises(ioda.IODAError, match="needs an IODA step"):  # the default condition
        ioda.Controller(_echo, partition)


def test_the_controller_refuses_a_batch_naming_its_shape():
    ctrl = ioda.Controller(_echo, ioda.Partition([0], 2), "rl")
    with pytest.raises(ioda.IODAError, match=r"got shape \(2, 2\); step a batch one row at a time"):
        ctrl.act(np.zeros((2, 2)), [0.0])


def test_sb3_policy_acts_deterministically():
    """Mutation: `deterministic=True` as False (SAC then samples)."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    env = gym.make("Pendulum-v1")
    model = SAC("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [8]})
    obs, _ = env.reset(seed=0)
    act = ioda.sb3_policy(model)
    first = act(obs)
    np.testing.assert_array_equal(first, model.predict(obs, deterministic=True)[0])
    assert all(np.array_equal(first, act(obs)) for _ in range(5))


# -- the IODA step -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def forest_step():
    history = trajectories(1500, 3, seed=4)
    return ioda.build(history, detector="iforest", metric="l1", search="kdtree")


def test_a_state_scoring_exactly_the_threshold_is_familiar():
    """Mutation: `~(score <= threshold)` as `~(score < threshold)` (`score > t` is the rule)."""
    history = trajectories(400, 3, seed=6)
    step = ioda.build(history, detector="iforest", metric="l1", search="kdtree",
                      detector_params={"quantile": 1.0})
    top = history.states[np.argmax(step.detector.decision_scores_)]
    _, ood, info = step.imagine(top)
    assert info["score"][0] == step.detector.threshold_ and not ood[0]


def test_a_familiar_batch_comes_back_as_it_is_with_its_scores(forest_step):
    """Mutations of the early return: its info keys, and projecting when nothing is OOD."""
    X = np.ascontiguousarray(forest_step.history.states[::151] + 1e-4)
    out, ood, info = forest_step.imagine(X)
    assert not ood.any() and out is X  # nothing projected, nothing copied
    np.testing.assert_array_equal(info["score"], forest_step.detector.score(X))
    assert np.isnan(info["distance"]).all() and info["distance"].dtype == np.float64
    assert (info["index"] == -1).all() and info["index"].dtype == np.int64


def test_a_mixed_batch_projects_only_its_ood_rows_through_a_detector_of_its_own(forest_step):
    """Mutations: querying all rows, or none, when the detector does not share the search."""
    history = forest_step.history
    rng = np.random.default_rng(1)
    near = history.states[rng.choice(len(history), 6)] + rng.normal(scale=1e-3, size=(6, 3))
    far = far_states(history, 3, seed=8)
    batch = np.concatenate([near[:3], far[:1], near[3:], far[1:]])
    out, ood, info = forest_step.imagine(batch)
    expected_ood = np.array([False] * 3 + [True] + [False] * 3 + [True, True])
    np.testing.assert_array_equal(ood, expected_ood)
    np.testing.assert_array_equal(out[~ood], batch[~ood])
    truth = np.abs(batch[ood][:, None, :] - history.states[None]).sum(-1)
    np.testing.assert_array_equal(info["index"][ood], truth.argmin(1))
    np.testing.assert_allclose(info["distance"][ood], truth.min(1), rtol=1e-12)
    np.testing.assert_array_equal(out[ood], history.states[info["index"][ood]])
    assert (info["index"][~ood] == -1).all() and np.isnan(info["distance"][~ood]).all()


def test_the_too_far_error_names_the_row(forest_step):
    import warnings

    batch = np.array([[0.0, 0.0, 0.0], [1.7e308, -1.7e308, 1.7e308]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(ioda.IODAError, match=r"^state 1 is too far .* under the kdtree search"):
            forest_step.imagine(batch)


class _Nameless(ioda.Detector):
    """A detector written without a `name`: messages and provenance use its class name."""

    def _fit(self, X):
        self.center_ = X.mean(axis=0)

    def _score(self, X):
        return np.abs(X - self.center_).sum(1)


def test_a_part_without_a_name_is_labelled_by_its_class():
    history = trajectories(300, 2, seed=0)
    metric = ioda.create("metric", "l1").fit(history.states)
    search = ioda.create("search", "kdtree").fit(history.states, metric)
    step = ioda.IODA(_Nameless().fit(history.states), search, history, metric=metric)
    assert step.provenance["detector"] == "_Nameless"
    with pytest.raises(ioda.IODAError, match="the detector _Nameless is not fitted"):
        ioda.IODA(_Nameless(), search, history)


# -- building an IODA step from parts ------------------------------------------------------


@pytest.fixture(scope="module")
def parts():
    history = trajectories(300, 2, seed=9)
    metric = ioda.create("metric", "l1").fit(history.states)
    search = ioda.create("search", "brute").fit(history.states, metric)
    knn = ioda.create("detector", "knn").fit_with_search(history.states, search)
    return history, metric, search, knn


def test_an_unfitted_part_is_refused_by_role_and_name(parts):
    history, metric, search, knn = parts
    with pytest.raises(ioda.IODAError, match=r"^the detector knn is not fitted \(it has no threshold_\); "
                                              r"IODA takes fitted parts \(ioda.build fits them\)$"):
        ioda.IODA(ioda.create("detector", "knn"), search, history)
    with pytest.raises(ioda.IODAError, match=r"^the search kdtree is not fitted; IODA takes fitted "
                                              r"parts \(ioda.build fits them\)$"):
        ioda.IODA(knn, ioda.create("search", "kdtree"), history)
    with pytest.raises(ioda.IODAError, match=r"^the metric l2 is not fitted; IODA"):
        ioda.IODA(knn, search, history, metric=ioda.create("metric", "l2"))


def test_a_detector_whose_fit_failed_midway_is_not_fitted(parts):
    """Mutation: the detector judged by scikit-learn's rule (any `_` attribute) instead of
    by `threshold_`: a fit that failed after setting `dim_` leaves such a detector."""
    history, _, search, _ = parts
    det = ioda.create("detector", "iforest", n_estimators=0)
    with pytest.raises(ioda.IODAError, match="n_estimators"):
        det.fit(history.states)
    assert hasattr(det, "dim_") and not hasattr(det, "threshold_")
    with pytest.raises(ioda.IODAError, match=r"the detector iforest is not fitted \(it has no threshold_\)"):
        ioda.IODA(det, search, history)


def test_sharing_the_search_needs_a_detector_that_declares_it(parts):
    history, _, search, _ = parts
    forest = ioda.create("detector", "iforest").fit(history.states)
    with pytest.raises(ioda.IODAError, match=r"^detector iforest does not declare shares_search, so it "
                                              r"cannot score through the projection's search$"):
        ioda.IODA(forest, search, history, detector_shares_search=True)


@pytest.mark.parametrize("k", [1, 300])
def test_k_from_1_to_the_history_size_is_accepted(parts, k):
    history, _, search, knn = parts
    det = ioda.create("detector", "knn").fit_with_search(history.states, search)
    det.k = k  # the bounds of what the step accepts
    step = ioda.IODA(det, search, history, detector_shares_search=True)
    assert step._k == k


@pytest.mark.parametrize("k", [0, 301, 2.0, np.float64(1.0)])
def test_k_outside_or_not_an_integer_is_refused(parts, k):
    history, _, search, _ = parts
    det = ioda.create("detector", "knn").fit_with_search(history.states, search)
    det.k = k
    with pytest.raises(ioda.IODAError, match=rf"^detector knn asks for k={re.escape(repr(k))} neighbours; "
                                              r"the history has 300 states$"):
        ioda.IODA(det, search, history, detector_shares_search=True)


class _TwoScores(ioda.Detector):
    """A broken plugin: two scores for one state."""

    name = "two_scores"

    def _fit(self, X):
        pass

    def _score(self, X):
        return np.zeros(2 * len(X))


def test_a_detector_scoring_one_state_as_two_is_refused(parts):
    history, _, search, _ = parts
    det = _TwoScores(quantile=0.5)
    det.dim_, det.threshold_ = 2, 0.0
    with pytest.raises(ioda.IODAError, match=r"^the detector two_scores scored one state as shape \(2,\), "
                                              r"expected \(1,\)$"):
        ioda.IODA(det, search, history)


def test_a_part_for_another_dimension_is_refused_naming_the_failure(parts):
    history, _, search, _ = parts
    other = ioda.create("detector", "iforest").fit(trajectories(100, 3, seed=0).states)
    with pytest.raises(ioda.IODAError, match=r"^the detector iforest cannot handle states of the history's "
                                              r"dimension 2: IODAError: states have dimension 2"):
        ioda.IODA(other, search, history)


def test_a_search_for_another_dimension_is_refused_naming_it(parts):
    history, _, _, knn = parts
    other = trajectories(100, 3, seed=0).states
    search = ioda.create("search", "kdtree").fit(other, ioda.create("metric", "l1").fit(other))
    with pytest.raises(ioda.IODAError, match=r"^the search kdtree cannot handle states of the history's "
                                              r"dimension 2: IODAError: states have dimension 2"):
        ioda.IODA(knn, search, history)


def test_a_search_over_another_history_is_refused(parts):
    """Mutations of `0 <= index < len(history)`: the probe's nearest state is index n here."""
    history, metric, _, knn = parts
    n = len(history)
    bigger = np.concatenate([history.states[:-1], [[50.0, 50.0]], history.states[-1:]])
    search = ioda.create("search", "brute").fit(bigger, metric)
    assert search.query(history.states[-1:], 1)[1][0, 0] == n
    with pytest.raises(ioda.IODAError, match=rf"^the search brute does not index this history of {n} "
                                              rf"states \(query gave indices \[\[{n}\]\]\)$"):
        ioda.IODA(knn, search, history)


def test_a_probe_whose_nearest_state_is_the_first_is_accepted():
    """Mutation: `0 <= index` as `0 < index` (or `1 <=`)."""
    states = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [0.0, 0.0]])
    history = ioda.History(states)
    metric = ioda.create("metric", "l1").fit(states)
    search = ioda.create("search", "brute").fit(states, metric)
    assert search.query(states[-1:], 1)[1][0, 0] == 0  # a tie, broken toward the first
    det = ioda.create("detector", "iforest").fit(states)
    assert ioda.IODA(det, search, history).search is search


def test_the_step_needs_a_history_of_two_states_or_more():
    """Mutations: `< 2` as `<= 2` or `< 3`; the message's type name."""
    two = ioda.History(np.array([[0.0, 0.0], [1.0, 1.0]]))
    metric = ioda.create("metric", "l1").fit(two.states)
    search = ioda.create("search", "brute").fit(two.states, metric)
    det = ioda.create("detector", "iforest").fit(two.states)
    assert len(ioda.IODA(det, search, two).history) == 2
    with pytest.raises(ioda.IODAError, match="^the history must hold at least 2 states, got 1$"):
        ioda.IODA(det, search, ioda.History(np.zeros((1, 2))))
    with pytest.raises(ioda.IODAError, match="^history must be an ioda.History, got ndarray$"):
        ioda.IODA(det, search, two.states)
