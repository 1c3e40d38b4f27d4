"""The ioda-bench Hydra app: composition, bad configs, results files, resume."""

import csv
import json

import numpy as np
import pandas as pd
import pytest
from hydra.errors import ConfigCompositionException, MissingConfigException

import ioda
from ioda.bench.app import run
from ioda.bench.compose import compose
from ioda.bench.configs import plugin_params

FAST = ["episodes=1", "task.history_rollouts=40", "task.max_steps=60", "progress=false"]


@pytest.fixture
def cfg_of(tmp_path):
    def make(*overrides):
        return compose("config", [f"cache_dir={tmp_path / 'cache'}", *overrides])

    return make


@pytest.mark.parametrize("kind", ["detector", "metric", "search"])
def test_every_plugin_is_a_config_choice_that_instantiates(cfg_of, kind):
    for name in ioda.registry(kind):
        cfg = cfg_of(f"{kind}={name}")
        assert cfg[kind].name == name
        assert isinstance(ioda.create(kind, name, **plugin_params(cfg[kind])), ioda.registry(kind)[name])


def test_every_condition_option_composes(cfg_of):
    from importlib.resources import files

    options = [p.stem for p in (files("ioda.conf") / "condition").iterdir() if p.name.endswith(".yaml")]
    assert sorted(options) == sorted(ioda.CONDITIONS)
    for option in options:
        assert cfg_of(f"condition={option}").condition.name == option


@pytest.mark.parametrize("task", list(ioda.registry("task")))
def test_every_task_and_each_of_its_users_compose_and_instantiate(cfg_of, task):
    from ioda.bench.configs import task_users, user_factory

    cls = ioda.registry("task")[task]
    default = cfg_of(f"task={task}")
    assert default.task.name == task and default.user.name == cls.default_user
    users = task_users(task)
    assert cls.default_user in users
    for user in users:
        cfg = cfg_of(f"task={task}", f"user={user}")
        assert cfg.user.task == task and callable(user_factory(cfg))


def test_a_user_of_another_task_is_refused_listing_the_tasks_users(cfg_of):
    from ioda.bench.configs import user_factory

    with pytest.raises(ioda.IODAError, match="task 'nav2d' has no user 'reactive'.*nav2d users: x_position"):
        user_factory(cfg_of("task=nav2d", "user=reactive"))


@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_each_condition_runs_and_writes_complete_results(cfg_of, tmp_path, condition):
    cfg = cfg_of(f"condition={condition}", "detector=knn", *FAST)
    summary = run(cfg, tmp_path / "out")
    with open(tmp_path / "out" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["condition"] == condition
    assert {"success", "subgoals_reached", "ood_fraction", "expectation_deviation",
            "ioda_ms_per_step", "steps"} <= set(rows[0])
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert saved["summary"] == summary and saved["config"]["condition"]["name"] == condition


def test_resume_skips_a_complete_job(cfg_of, tmp_path):
    cfg = cfg_of("condition=rl", *FAST)
    run(cfg, tmp_path / "out")
    stamp = (tmp_path / "out" / "results.csv").stat().st_mtime_ns
    run(cfg_of("condition=rl", "resume=true", *FAST), tmp_path / "out")
    assert (tmp_path / "out" / "results.csv").stat().st_mtime_ns == stamp
    from ioda.core.results import ConfigMismatch

    # Issue 24: a complete job of another config is kept, not silently replaced.
    with pytest.raises(ConfigMismatch, match=r"seed: 0 \(kept\) -> 1 \(this run\)"):
        run(cfg_of("condition=rl", "resume=true", "seed=1", *FAST), tmp_path / "out")
    assert (tmp_path / "out" / "results.csv").stat().st_mtime_ns == stamp


def test_a_key_typo_fails_before_any_work(cfg_of):
    with pytest.raises(ConfigCompositionException, match="episodez"):
        cfg_of("episodez=3")


def test_a_plugin_parameter_typo_fails(cfg_of):
    with pytest.raises(ConfigCompositionException, match="n_treez"):
        cfg_of("detector=iforest", "detector.n_treez=3")


def test_an_unknown_group_option_lists_the_choices(cfg_of):
    with pytest.raises(MissingConfigException, match="(?s)deep_svdd.*iforest.*knn"):
        cfg_of("detector=svdd")


def test_a_missing_policy_names_the_command_that_creates_it(cfg_of, tmp_path):
    cfg = cfg_of(f"task.policy={tmp_path / 'none.zip'}", *FAST)
    with pytest.raises(ioda.IODAError, match="python -m ioda.tasks.nav2d.train"):
        run(cfg, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_history_of_the_wrong_dimension_is_refused(cfg_of, tmp_path):
    import numpy as np

    path = ioda.History(np.zeros((10, 3))).save(tmp_path / "h.npz")
    with pytest.raises(ioda.IODAError, match="dimension 3, but nav2d observations have 4"):
        run(cfg_of(f"task.history={path}", *FAST), tmp_path / "out")


def test_an_unknown_variant_or_user_is_refused(cfg_of, tmp_path):
    with pytest.raises(ioda.IODAError, match="unknown nav2d variant 'c'; available: leave_penalty, return"):
        run(cfg_of("task.variant=c", *FAST), tmp_path / "out")
    with pytest.raises(ioda.IODAError, match="nav2d users: x_position"):
        run(cfg_of("user=reactive", *FAST), tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_ioda_bench_console_script(tmp_path, condition):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(sys.executable).parent / "ioda-bench"
    done = subprocess.run([str(script), f"condition={condition}", "detector=deep_svdd", *FAST,
                           f"hydra.run.dir={tmp_path / 'run'}", f"cache_dir={tmp_path / 'cache'}"],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "| trials | 1 |" in done.stdout
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["summary"]["condition"] == condition


def test_the_search_that_ran_is_in_the_results(cfg_of, tmp_path):
    run(cfg_of("condition=ioda", "detector=knn", "search=faiss", *FAST), tmp_path / "out")
    with open(tmp_path / "out" / "results.csv") as f:
        row = next(csv.DictReader(f))
    assert row["search_used"] == "faiss" and row["search_fallback"] == ""
    assert row["detector_shares_search"] == "True"  # knn's own metric/search did not run
    run(cfg_of("condition=ioda", "detector=iforest", "search=faiss", *FAST), tmp_path / "own")
    with open(tmp_path / "own" / "results.csv") as f:
        assert next(csv.DictReader(f))["detector_shares_search"] == "False"


@pytest.mark.parametrize("experiment", ["paper_nav2d", "paper_pour", "compare_nav2d", "compare_all"])
def test_experiment_presets_compose_as_sweeps(experiment):
    cfg = compose("config", [f"+experiment={experiment}"], return_hydra_config=True)
    assert str(cfg.hydra.mode) == "RunMode.MULTIRUN"
    assert cfg.hydra.sweeper.params


@pytest.mark.parametrize("override", ["episodes=abc", "seed=abc", "detector.quantile=abc",
                                      "detector=knn", "progress=maybe", "search.leafsize=1.5"])
def test_a_value_of_the_wrong_type_is_a_hydra_error_before_any_work(cfg_of, override):
    if override == "detector=knn":  # the control: a right-typed choice composes
        assert cfg_of(override, "detector.k=3").detector.k == 3
        return
    from omegaconf.errors import ValidationError

    with pytest.raises((ConfigCompositionException, ValidationError)):
        cfg_of(override)


@pytest.mark.parametrize("override", ["episodes=0", "episodes=-1", "seed=-2"])
def test_an_out_of_range_option_fails_before_any_work(cfg_of, tmp_path, override):
    with pytest.raises(ioda.IODAError, match=override.split("=")[0]):
        run(cfg_of(override, *FAST[1:]), tmp_path / "out")
    assert not (tmp_path / "out").exists()


# -- resume and the report trust only whole jobs ----------------------------------------------

@pytest.fixture
def finished_job(tmp_path):
    def cfg(*extra):
        return compose("config", ["condition=rl", "episodes=3", "progress=false",
                                  "task.max_steps=30", "task.history_rollouts=20",
                                  f"cache_dir={tmp_path / 'cache'}", *extra])

    out = tmp_path / "sweep" / "0"
    run(cfg(), out)
    return cfg, out, run


def _mtime(path):
    return path.stat().st_mtime_ns


@pytest.mark.parametrize("damage", ["cut_rows", "random_bytes", "corrupt_summary", "drop_arrays"])
def test_resume_reruns_a_job_whose_files_are_not_whole(finished_job, damage, caplog):
    cfg, out, run = finished_job
    results = out / "results.csv"
    if damage == "cut_rows":
        results.write_text("\n".join(results.read_text().splitlines()[:-1]) + "\n")
    elif damage == "random_bytes":
        results.write_bytes(np.random.default_rng(0).bytes(300))
    elif damage == "corrupt_summary":
        (out / "summary.json").write_text('{"summary": {"tri')
    else:
        (out / "trajectories.npz").unlink()
    with caplog.at_level("WARNING", logger="ioda.bench"):
        summary = run(cfg("resume=true"), out)
    assert "not complete" in caplog.text and summary["trials"] == 3
    assert len(pd.read_csv(results)) == 3


def test_resume_skips_a_whole_job(finished_job):
    cfg, out, run = finished_job
    before = _mtime(out / "results.csv")
    run(cfg("resume=true"), out)
    assert _mtime(out / "results.csv") == before


def test_the_report_lists_an_unreadable_job_and_reports_the_rest(finished_job, capsys):
    from ioda.report.cli import main as report_main

    cfg, out, run = finished_job
    broken = out.parent / "1"
    run(cfg("seed=1"), broken)
    (broken / "results.csv").write_bytes(b"\x00\xff garbage")
    assert report_main([str(out.parent)]) == 0
    assert "skipped 1:" in capsys.readouterr().err
    report = (out.parent / "report" / "report.md").read_text()
    assert "Unreadable jobs" in report and "- 1: results.csv is not the file" in report
    assert set(pd.read_csv(out.parent / "report" / "results.csv")["job"].astype(str)) == {"0"}
