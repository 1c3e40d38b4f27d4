"""The report: it rebuilds from its CSV, reads job folders through the one reader, and draws
its figures without pyplot."""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import ioda
from ioda.core.results import (
    IncompleteJob,
    collect,
    read_job,
    read_jobs,
    write_error,
    write_results,
)
from ioda.report.cli import main as report_main
from ioda.report.report import (
    TaskMetrics,
    combination_table,
    replicated,
    task_metrics,
    write_report,
)
from ioda.stats import compare, mean_ci


@pytest.fixture
def small_csv(tmp_path):
    rows = []
    for condition, successes in (("rl", [1, 0, 0, 1]), ("ioda", [1, 1, 1, 0])):
        for i, s in enumerate(successes):
            rows.append({"job": condition, "task": "nav2d", "variant": "leave_penalty",
                         "level": "near", "user": "auto", "condition": condition,
                         "detector": "deep_svdd", "metric": "l1", "search": "kdtree", "seed": 0,
                         "episode": i, "success": bool(s), "score": float(s),
                         "steps": 100 + 10 * i, "ioda_ms_per_step": 0.05,
                         "expectation_deviation": 0.1 * (2 - s)})
    path = tmp_path / "results.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_report_rebuilds_from_the_csv_alone(small_csv, capsys):
    assert report_main([str(small_csv)]) == 0
    text = (small_csv.parent / "report.md").read_text()
    assert "| ioda/deep_svdd/l1/kdtree | 4 |" in text and "| rl | 4 |" in text
    c = compare([1, 1, 1, 0], [1, 0, 0, 1])
    assert f"| {c.t:.3g} | {c.p:.3g} | {c.bf10:.3g} |" in text
    # four episodes per combination: the report says that is too few for the test
    assert "Too few units (fewer than 5 units in a group" in text
    assert "ioda/deep_svdd/l1/kdtree against rl (n = 4 and 4)" in text
    assert "Pearson r = -1" in text  # deviation is exactly 0.1 * (2 - success)
    picture = small_csv.parent / "nav2d_variant_leave_penalty__level_near__user_auto_score.png"
    assert picture.stat().st_size > 0


def test_report_of_an_empty_directory_fails_clearly(tmp_path, capsys):
    assert report_main([str(tmp_path)]) == 2
    assert "no readable job results" in capsys.readouterr().err


# -- reading job folders (ioda.core.results) ---------------------------------------------


def test_a_job_is_read_back_with_its_rows_arrays_summary_and_config(tmp_path):
    rows = [{"episode": i, "score": float(i), "trajectory": np.full((3, 2), i)} for i in range(2)]
    write_results(tmp_path / "job", rows, {"episodes": 2})
    job = read_job(tmp_path / "job")
    assert job.rows["score"].tolist() == [0.0, 1.0] and job.error is None
    assert job.summary["trials"] == 2 and job.config == {"episodes": 2}
    assert sorted(job.arrays()) == ["trajectory_0", "trajectory_1"]
    assert [a["trajectory"][0, 0] for a in job.trial_arrays()] == [0, 1]


def test_a_failed_job_is_one_row_of_its_columns_and_error(tmp_path):
    write_error(tmp_path, {"detector": "knn"}, ValueError("boom"), "tb")
    job = read_job(tmp_path)
    assert job.error == "ValueError: boom" and job.arrays() == {} and job.summary is None
    assert job.rows.to_dict("records") == [{"detector": "knn", "error": "ValueError: boom"}]


def test_a_job_whose_files_are_not_whole_is_refused_and_listed_not_read(tmp_path):
    write_results(tmp_path / "a", [{"episode": 0, "score": 1.0}], {})
    write_results(tmp_path / "b", [{"episode": 0, "score": 2.0}], {})
    with open(tmp_path / "b" / "results.csv", "a") as f:
        f.write("1,3.0\n")
    with pytest.raises(IncompleteJob, match="results.csv is not the file summary.json recorded"):
        read_job(tmp_path / "b")
    with pytest.raises(IncompleteJob, match="holds no job"):
        read_job(tmp_path)
    skipped = []
    assert [j.folder.name for j in read_jobs(tmp_path, skipped)] == ["a"]
    assert skipped == ["b: results.csv is not the file summary.json recorded (truncated or changed)"]
    assert collect(tmp_path)["score"].tolist() == [1.0]


# -- figures: drawn on matplotlib.figure.Figure ---------------------------------------------


def test_no_module_of_ioda_imports_pyplot_or_switches_the_backend():
    """Figures are drawn on `matplotlib.figure.Figure`; only `save_figure` names pyplot, to
    close a figure that a caller made with it."""
    root = Path(ioda.__file__).parent
    offenders = [str(path.relative_to(root)) for path in root.rglob("*.py")
                 if path.name != "files.py" and re.search(r"matplotlib\.use\(|import matplotlib\.pyplot|"
                                                         r"from matplotlib import pyplot",
                                                         path.read_text())]
    assert offenders == []


# -- moved from the mutation tests: each docstring names the mutation it kills ------------

# -- the report: collecting the jobs ----------------------------------------------------------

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


# -- the report: the Markdown ------------------------------------------------------------------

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
    assert cells[:4] == ["a", "4", "1", f"2.5 ± {mean_ci([1.0, 2.0, 3.0, 4.0])[1]:.2g}"]
    assert cells[4].startswith("0.75 ± ") and cells[5] == "10 ± 0"
    assert cells[6:] == ["n/a", "n/a"]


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


def test_the_report_says_what_the_columns_it_holds_mean_from_the_tasks_own_table():
    """`Task.columns` is read by the report: the pour columns present (a pattern included),
    none that the results lack."""
    from ioda.report.report import column_glossary

    frame = pd.DataFrame({"pour_error": [1.0], "bin_1_g": [2.0], "bin_2_g": [3.0]})
    text = "\n".join(column_glossary("pour", frame))
    assert "| `pour_error` | the paper's phi" in text and "| `bin_*_g` |" in text
    assert "time_on_task" not in text
    assert column_glossary("pour", pd.DataFrame({"nothing": [1]})) == []
    assert column_glossary("no_such_task", frame) == []
