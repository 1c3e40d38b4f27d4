"""Tests that kill the mutants a sampled mutation run finds in `ioda/core`, the built-in
plugins and `ioda/report` (`tools/mutation.py --sample`; docs/safety.md, "Mutation testing").

Each test names the change it tells apart; its inputs are chosen so that the original and
the changed code give different answers.
"""

import math

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

import ioda
from ioda.core.results import write_error, write_results
from ioda.report.aggregate import nested_mean_ci
from ioda.report.collect import collect
from ioda.report.leaderboard import (
    Entry,
    build,
    explain,
    ranking_table,
    separations,
    setting_table,
)
from ioda.report.report import (
    TaskMetrics,
    combination_table,
    replicated,
    task_metrics,
    write_report,
)

# -- the report: collecting the jobs ---------------------------------------------------------


def test_collect_gives_a_failed_job_one_row_with_its_columns_and_error(tmp_path):
    """Mutations: the failed job's `record["columns"]` or `"error"` key renamed, the `job`
    column inserted second instead of first."""
    write_results(tmp_path / "done", [{"episode": 0, "score": 1.0}, {"episode": 1, "score": 2.0}],
                  {})
    write_error(tmp_path / "failed", {"detector": "knn", "seed": 3}, ValueError("boom"), "tb")
    skipped = []
    frame = collect(tmp_path, skipped)
    assert skipped == [] and list(frame.columns[:1]) == ["job"]
    assert frame["job"].tolist() == ["done", "done", "failed"]
    failed = frame[frame["job"] == "failed"].iloc[0]
    assert failed["error"] == "ValueError: boom"
    assert (failed["detector"], failed["seed"]) == ("knn", 3)
    assert frame.loc[frame["job"] == "done", "score"].tolist() == [1.0, 2.0]


def test_collect_names_a_job_that_is_the_root_itself_dot(tmp_path):
    """Mutation: the name of the root job `"."` changed."""
    write_results(tmp_path, [{"episode": 0, "score": 1.0}], {})
    assert collect(tmp_path)["job"].tolist() == ["."]

# -- the report: the leaderboard ---------------------------------------------------------


def entry(name, iqm, by_setting, **detection):
    return Entry(detector=name, runs=4, iqm=(iqm, iqm - 0.1, iqm + 0.1), mean=(iqm, 0.05),
                 success=(iqm, 0.05), detection={k: (v, 0.0) for k, v in detection.items()},
                 cost=0.1, by_setting=by_setting)


def test_the_leaderboard_breaks_a_tie_in_iqm_by_the_mean_and_leaves_out_failed_jobs():
    """Mutations: the tie-break `-e.mean[0]` as `+e.mean[0]`; the `error` column read under
    another name; the success CI computed from nothing.

    `low` and `high` have the same IQM (0.5: a quarter cut from each end of four runs) and
    means 0.4 and 0.85; a failed job of a third detector must not make an entry.
    """
    rows = [{"job": f"{d}{seed}", "task": "nav2d", "condition": "ioda", "detector": d,
             "variant": "return", "level": "far", "policy_seed": seed, "episode": 0,
             "score": score, "success": seed < wins, "ioda_ms_per_step": 0.1, "error": ""}
            for d, scores, wins in (("low", [0.0, 0.5, 0.5, 0.6], 2),
                                    ("high", [0.4, 0.5, 0.5, 2.0], 3))
            for seed, score in enumerate(scores)]
    rows.append({"job": "failed", "task": "nav2d", "condition": "ioda", "detector": "crashed",
                 "variant": "return", "level": "far", "policy_seed": 0, "episode": 0,
                 "score": 9.0, "success": True, "ioda_ms_per_step": 0.1, "error": "ValueError"})
    entries, keys = build(pd.DataFrame(rows), "nav2d", "score", reps=50)
    assert [e.detector for e in entries] == ["high", "low"] and keys == ["variant", "level"]
    assert entries[0].iqm[0] == entries[1].iqm[0] == 0.5
    assert entries[0].mean[0] == pytest.approx(0.85) and entries[1].mean[0] == pytest.approx(0.4)
    assert entries[0].success[0] == pytest.approx(0.75) and entries[1].success[0] == 0.5


@pytest.fixture
def two_entries():
    """`knn` with detection numbers and a setting without a CI; `never` with neither."""
    knn = Entry(detector="knn", runs=4, iqm=(0.8, 0.7, 0.9), mean=(0.8, 0.05),
                success=(0.75, 0.1), cost=0.1234,
                detection={"auroc_outside": (0.95, 0.01), "tpr_outside": (0.9, 0.0),
                           "fpr_outside": (0.05, 0.0), "flagged_fraction": (0.125, 0.0)},
                by_setting={"far": (0.9, 0.01), "near": (0.7, math.nan)})
    never = Entry(detector="never", runs=3, iqm=(0.6, 0.5, 0.7), mean=(0.6, 0.05),
                  success=(0.5, 0.2), cost=0.0, detection={}, by_setting={"far": (0.5, 0.02)})
    return [knn, never]


def test_the_ranking_table_of_two_entries(two_entries):
    """Mutations: the column names, the `n/a` of a missing number, the digits of the cost."""
    assert ranking_table(two_entries, "score").splitlines() == [
        "| rank | detector | runs | score IQM [95% CI] | score mean | success | AUROC outside "
        "| TPR / FPR outside | flagged | ms / step |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        "| 1 | `knn` | 4 | 0.80 [0.70, 0.90] | 0.80 ± 0.05 | 0.75 ± 0.10 | 0.95 ± 0.01 "
        "| 0.90 / 0.05 | 0.12 | 0.123 |",
        "| 2 | `never` | 3 | 0.60 [0.50, 0.70] | 0.60 ± 0.05 | 0.50 ± 0.20 | n/a | n/a / n/a "
        "| n/a | 0.000 |"]


def test_the_setting_table_and_the_separations(two_entries):
    """Mutations: the setting table's separators; `a.iqm[1] > b.iqm[2]` as `>=` (CIs that
    touch, 0.7 and 0.7, do not separate two entries)."""
    assert setting_table(two_entries, "score").splitlines() == [
        "| detector | far | near |", "| --- | --- | --- |",
        "| `knn` | 0.90 ± 0.01 | 0.70 |", "| `never` | 0.50 ± 0.02 | n/a |"]
    assert separations(two_entries) == []
    knn, never = two_entries
    never.iqm = (0.6, 0.5, 0.69)
    assert separations(two_entries) == [
        "`knn` > `never` (IQM 0.80 [0.70, 0.90] vs 0.60 [0.50, 0.69])"]


def test_the_explanations_of_two_entries(two_entries):
    """Mutations: the flagged share's key or digits, a missing TPR read without its NaN
    default, the lowest setting of the top entry."""
    knn, never = two_entries
    assert explain(knn, 1, two_entries) == (
        "**1. `knn`** (IQM 0.80) flags 12% of steps; 90% of the steps with `outside` (TPR) "
        "and 5% of the others (FPR), AUROC 0.95: it catches the unfamiliar states and leaves "
        "the familiar ones alone. Its lowest setting: near (0.70).")
    assert explain(never, 2, two_entries).startswith("**2. `never`** (IQM 0.60) flags n/a% of "
                                                      "steps: it catches")


def test_the_largest_gap_to_the_top_entry_compares_means_not_half_widths():
    """Mutation: the gap `top[s][0] - entry[s][0]` read as `top[s][1] - entry[s][0]`.

    The top entry's half-width is 0 in `near` and 0.9 in `far`: by the means the gap is
    in `near` (0.4 against 0.1), by the half-width in `far`.
    """
    top = entry("good", 0.85, {"near": (0.9, 0.0), "far": (0.8, 0.9)})
    worse = entry("worse", 0.6, {"near": (0.5, 0.01), "far": (0.7, 0.01)})
    text = explain(worse, 2, [top, worse])
    assert "largest gap to `good`: near (0.50 ± 0.01 against 0.90 ± 0.00)" in text


# -- the report: the Markdown --------------------------------------------------------------


def test_the_report_lists_unreadable_and_failed_jobs_under_their_headings(tmp_path):
    """Mutations: the headings' text, the blank line after the title, the `"error"` column
    tests that decide whether failed jobs are listed and kept out of the task sections (the
    failed job's task `crashed` gets no section)."""
    frame = pd.DataFrame([{"job": "failed", "task": "crashed", "error": "ValueError: boom\ntb"},
                          {"job": "done", "task": "nosuch", "error": np.nan}])
    lines = write_report(frame, tmp_path, skipped=["broken: results.csv is cut"]).read_text()
    lines = lines.splitlines()
    assert lines[:2] == ["# ioda report", ""]
    at = lines.index("## Unreadable jobs (left out)")
    assert lines[at + 2] == "- broken: results.csv is cut"
    at = lines.index("## Failed jobs and trials")
    assert lines[at + 4] == "| failed | ValueError: boom |"
    assert "## nosuch" in lines and "## crashed" not in lines


def test_the_combination_table_has_the_success_column_beside_the_main_metric():
    """Mutations: `spec.main != "success"` as `==`, `c in group` as `c not in group`."""
    frame = pd.DataFrame({"label": ["a"] * 4, "score": [1.0, 2.0, 3.0, 4.0],
                          "success": [1.0, 0.0, 1.0, 1.0], "steps": [10, 10, 10, 10]})
    table = combination_table(frame, TaskMetrics(main="score", time="steps",
                                                 lower_is_better=False)).splitlines()
    assert table[0] == ("| combination | trials | seeds | score | success | steps | "
                        "ioda_ms_per_step | expectation_deviation |")
    assert table[1] == "| --- | --- | --- | --- | --- | --- | --- | --- |"
    cells = [c.strip() for c in table[2].strip("|").split("|")]
    assert cells[:4] == ["a", "4", "1", f"2.5 ± {stats_half([1.0, 2.0, 3.0, 4.0]):.2g}"]
    assert cells[4].startswith("0.75 ± ") and cells[5] == "10 ± 0"
    assert cells[6:] == ["n/a", "n/a"]


def stats_half(values):
    from ioda.report.stats import mean_ci

    return mean_ci(values)[1]


def test_nested_means_flatten_values_and_groups_of_any_shape():
    """Mutation: `np.asarray(groups).reshape(-1)` as `.reshape(None)` (a column of groups
    then no longer matches the flat values)."""
    mean, half, n = nested_mean_ci([1.0, 2.0, 3.0, 5.0], [[0], [0], [1], [1]])
    assert (mean, n) == (pytest.approx(2.75), 2) and half == pytest.approx(
        stats_half([1.5, 4.0]))


def test_rows_without_a_policy_seed_do_not_make_a_second_seed():
    """Mutation: `nunique(dropna=True)` as `dropna=False` (a missing seed counted as one)."""
    assert not replicated(pd.DataFrame({"policy_seed": [0, 0, np.nan]}))
    assert replicated(pd.DataFrame({"policy_seed": [0, 1, np.nan]}))


def test_the_report_reads_which_way_a_task_metric_is_better():
    """Mutation: `lower_is_better=cls.lower_is_better` as `None`."""
    pour, held_fixed = task_metrics("pour")
    assert pour.lower_is_better is True and pour.main == "pour_error"
    assert task_metrics("nav2d")[0].lower_is_better is False
    assert task_metrics("no_such_task") is None and "user" in held_fixed


# -- the core ---------------------------------------------------------------------------------


class Line(gym.Env):
    """A point on a plane: the action moves it by a tenth of itself."""

    observation_space = gym.spaces.Box(-10.0, 10.0, (2,), dtype=np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = np.zeros(2)
        return self.s.copy(), {}

    def step(self, action):
        self.s = self.s + 0.1 * np.asarray(action)
        return self.s.copy(), 0.0, False, False, {}


class Right(ioda.User):
    def act(self, obs, info):
        return np.array([0.5])


def line_env(clip=True):
    controller = ioda.Controller(lambda obs: np.array([0.0, 0.25]), ioda.Partition([0], 2), "rl")
    return ioda.PartitionedControl(Line(), controller, clip=clip)


def test_an_episode_of_one_step_is_run_and_summarised():
    """Mutations: `max_steps < 1` as `< 2`; the summary's `ood_fraction` and
    `stopped_fraction` of a recorded episode replaced by NaN."""
    episode = ioda.run_episode(line_env(), Right(), 1, seed=0)
    assert episode.steps == 1 and episode.end == "max_steps"
    np.testing.assert_allclose(episode.observations[-1], [0.05, 0.025])
    summary = episode.summary()
    assert summary["steps"] == 1
    assert summary["ood_fraction"] == 0.0 and summary["stopped_fraction"] == 0.0


def test_the_wrapper_records_its_clip_choice_for_gymnasiums_spec():
    """Mutation: `RecordConstructorArgs.__init__` without `clip` (gymnasium rebuilds the
    wrapper from these kwargs, `env.spec`; the clip choice would be lost)."""
    env = line_env(clip=False)
    assert env._saved_kwargs["clip"] is False


def test_unsigned_episode_ids_that_fit_are_accepted():
    """Mutation: `kind == "u" and n and max > int64 max` as `kind == "u" or ...` (every
    unsigned id array refused)."""
    history = ioda.History(np.zeros((3, 2)), episode_ids=np.array([0, 0, 7], dtype=np.uint64))
    assert history.episode_ids.dtype == np.int64 and history.episode_ids.tolist() == [0, 0, 7]
    with pytest.raises(ioda.IODAError, match="must fit in int64"):
        ioda.History(np.zeros((1, 2)), episode_ids=np.array([2**63], dtype=np.uint64))


def test_the_expectation_deviation_is_the_l1_distance_from_w_to_the_next_state():
    """Mutation: `w - s_next` as `w + s_next`. W(0) = [0.05, 0.1]; s' = [0, 0.3]."""
    history = ioda.History(np.zeros((2, 2)), next_states=np.array([[0.0, 0.1], [0.0, 0.1]]))

    def effect(w, s, u):
        w[0] = s[0] + 0.05 * u[0]
        return w

    expectation = ioda.UserExpectation(history, effect)
    assert expectation.deviation(np.zeros(2), [1.0], [0.0, 0.3]) == pytest.approx(0.25)


def test_refusals_of_a_bad_history_name_the_cause():
    """Mutations: the messages for next_states of the wrong length and for a history that
    is not an ioda.History replaced (by None, by the type of None)."""
    with pytest.raises(ioda.IODAError, match=r"^next_states must have 3 rows like states, got 2$"):
        ioda.History(np.zeros((3, 2)), next_states=np.zeros((2, 2)))
    with pytest.raises(ioda.IODAError, match=r"must be an ioda\.History, got ndarray$"):
        ioda.UserExpectation(np.zeros((3, 2)), lambda w, s, u: w)


# -- the built-in plugins -------------------------------------------------------------------


def states(n=200, dim=3, seed=0):
    return np.random.default_rng(seed).normal(size=(n, dim))


def tampered(path, **changes):
    """Rewrite the .npz at `path` with some arrays replaced."""
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}
    arrays.update({key: np.asarray(value) for key, value in changes.items()})
    np.savez(path, **arrays)
    return path


def test_a_saved_deep_svdd_loads_with_its_parameters(tmp_path):
    """Mutation: `save` without the `params` array (the loaded detector gets the defaults
    but its hidden widths)."""
    from ioda.plugins.detectors.deep_svdd import DeepSVDD

    det = DeepSVDD(hidden_dims=(8, 4), epochs=2, quantile=0.9, seed=3).fit(states())
    loaded = DeepSVDD.load(det.save(tmp_path / "svdd.npz"))
    assert loaded.get_params() == det.get_params()


def test_a_saved_learned_metric_loads_with_its_window(tmp_path):
    """Mutation: the loaded metric built with `window=None` instead of the file's window."""
    from ioda.plugins.metrics.learned import Learned

    metric = Learned(hidden_dims=(8,), embed_dim=4, window=5, epochs=1, seed=0).fit(states())
    loaded = Learned.load(metric.save(tmp_path / "learned.npz"))
    assert loaded.window == 5
    np.testing.assert_allclose(loaded.embed(states(5)), metric.embed(states(5)))


def test_a_learned_metric_file_of_another_format_is_refused(tmp_path):
    """Mutation: `shape != () or str(format) != _FORMAT` as `and` (a scalar format string of
    another version would pass)."""
    from ioda.plugins.metrics.learned import Learned

    path = Learned(hidden_dims=(8,), embed_dim=4, epochs=1).fit(states()).save(tmp_path / "m.npz")
    with pytest.raises(ioda.IODAError, match="not an ioda learned metric file"):
        Learned.load(tampered(path, format="ioda-learned-metric-0"))


def test_a_faiss_file_with_a_bad_scale_is_refused_even_with_good_probes(tmp_path):
    """Mutation: `scale_ > 0 and probes_.ndim == 2 ...` as `scale_ > 0 or probes_.ndim == 2
    ...` (good probes would let any centre or scale through)."""
    pytest.importorskip("faiss")
    from ioda.plugins.metrics.lp import L2
    from ioda.plugins.searches.faiss_search import Faiss

    metric = L2().fit(states())
    path = Faiss().fit(states(), metric).save(tmp_path / "faiss.npz")
    with pytest.raises(ioda.IODAError, match="inconsistent faiss index file"):
        Faiss.load(tampered(path, scale=-1.0), metric)


def test_mahalanobis_needs_two_states_and_says_so():
    """Mutations: `as_states(X, name="history", min_rows=2)` without the name or the minimum."""
    from ioda.plugins.metrics.mahalanobis import Mahalanobis

    with pytest.raises(ioda.IODAError, match=r"^history must hold at least 2 row\(s\), got 1$"):
        Mahalanobis().fit(np.zeros((1, 3)))


def test_the_learned_metric_is_the_same_on_a_shifted_and_scaled_history():
    """Mutations: the standardisation `(X - mean) / scale` of the training states as
    `X + mean`; the scale guard `np.where(std > eps, std, 1)` as `np.where(None, ...)`
    (no scaling). Trained on 10 X + 100 with the same seed, the metric must measure
    10 Y + 100 as the metric trained on X measures Y."""
    from ioda.plugins.metrics.learned import Learned

    X, Y = states(), states(6, seed=1)
    a = Learned(hidden_dims=(8,), embed_dim=4, epochs=2, seed=0).fit(X)
    b = Learned(hidden_dims=(8,), embed_dim=4, epochs=2, seed=0).fit(10 * X + 100)
    np.testing.assert_allclose(b.scale_, 10 * a.scale_, rtol=1e-9)
    np.testing.assert_allclose(b.distance(10 * Y[:3] + 100, 10 * Y[3:] + 100),
                               a.distance(Y[:3], Y[3:]), rtol=1e-3)


def _iforest_bad_seed():
    from ioda.plugins.detectors.iforest import IForest

    IForest(seed=-1).fit(states())


def _learned_bad_lr():
    from ioda.plugins.metrics.learned import Learned

    Learned(lr=0.0).fit(states())


def _brute_overflowing_history():
    from ioda.plugins.metrics.lp import L2
    from ioda.plugins.searches.brute import BruteForce

    BruteForce().fit(1e200 * states(), L2().fit(states()))


@pytest.mark.parametrize(("refused", "message"), [
    (_iforest_bad_seed, r"^iforest: seed must be an integer"),
    (_learned_bad_lr, r"^learned: lr must be a finite number > 0, got 0\.0"),
    (_brute_overflowing_history, r"^brute: the history spans up to"),
])
def test_a_refusal_names_the_plugin_that_refuses(refused, message):
    """Mutations: `owner=self` dropped from the seed, `lr` and span checks (the message
    would no longer say which plugin refused)."""
    with pytest.raises(ioda.IODAError, match=message):
        refused()
