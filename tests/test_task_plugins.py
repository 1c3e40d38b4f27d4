"""A task from another package, found through the ``ioda`` entry point, runs like a built-in.

The package is laid out on ``sys.path`` as pip would install it: a module with a Task
subclass, its config folder (task node, one user) and a dist-info with the entry point.
It then appears in ``ioda-bench task=...``, in a ``task=glob(*)`` sweep and in ``ioda-report``.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from fake_distribution import install_distribution
from hydra.errors import ConfigCompositionException

import ioda
from ioda.bench.app import run
from ioda.bench.compose import compose
from ioda.bench.configs import register_plugin_configs
from ioda.core import plugins
from ioda.report.cli import main as report_main

LINE_MODULE = Path(__file__).parent / "ioda_public_plugins" / "line.py"
HOOK = "\n\n@ioda.hookimpl\ndef register_tasks():\n    return [Line]\n"


def install_line(site, monkeypatch, *, drop: str | None = None, task_yaml: str = "max_steps: 40\n"):
    """Lay out the ``ioda-line`` distribution in ``site`` and put it on sys.path, as pip would.

    The module is the line task of ``tests/ioda_public_plugins/line.py`` with its hook;
    ``drop`` leaves out the line that sets that class attribute.
    """
    (site / "line_conf" / "user").mkdir(parents=True)
    module = LINE_MODULE.read_text() + HOOK
    if drop is not None:
        module = "\n".join(line for line in module.splitlines()
                           if not line.strip().startswith((f"{drop} = ", f"{drop}: ")))
    (site / "line_conf" / "task.yaml").write_text(task_yaml)
    (site / "line_conf" / "user" / "line_to_origin.yaml").write_text(
        "_target_: ioda_line.ToOrigin\ngain: 5.0\n")
    (site / "line_conf" / "study").mkdir()
    (site / "line_conf" / "study" / "line_pilot.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /task: line\n"
        "study:\n  name: line_pilot\n  task: line\n  conditions: [rl, ioda]\n")
    install_distribution(site, monkeypatch, "line", module, "line")
    return site


@pytest.fixture
def installed_task(tmp_path, monkeypatch):
    """The ``ioda-line`` distribution laid out on sys.path, as pip would install it."""
    yield install_line(tmp_path / "site", monkeypatch)
    sys.modules.pop("ioda_line", None)
    plugins._pm = None


def compose_cfg(tmp_path, *overrides):
    return compose("config", [f"cache_dir={tmp_path / 'cache'}", "progress=false", *overrides])


def test_the_task_is_registered_and_composes_with_its_own_user(installed_task, tmp_path):
    assert set(ioda.registry("task")) >= {"line", "nav2d", "pour"}
    cfg = compose_cfg(tmp_path, "task=line")
    assert cfg.task.name == "line" and cfg.task.max_steps == 40
    assert cfg.user.name == "line_to_origin" and cfg.user.task == "line"


def test_the_task_ships_a_study_protocol_in_its_config_folder(installed_task):
    cfg = compose("play", ["+study=line_pilot"])
    assert cfg.study.name == "line_pilot" and cfg.task.name == "line"
    assert cfg.user.name == "line_to_origin"


def test_a_task_value_of_the_wrong_type_is_a_hydra_error(installed_task, tmp_path):
    with pytest.raises(ConfigCompositionException, match="task.max_steps=many"):
        compose_cfg(tmp_path, "task=line", "task.max_steps=many")


@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_the_task_runs_in_ioda_bench_under_each_condition(installed_task, tmp_path, condition):
    cfg = compose_cfg(tmp_path, "task=line", f"condition={condition}", "detector=knn", "episodes=3")
    summary = run(cfg, tmp_path / "out")
    rows = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(rows) == 3 and set(rows["task"]) == {"line"} and summary["trials"] == 3
    assert (rows["final_distance"] >= 0).all() and (rows["steps"] >= 1).all()
    assert rows["expectation_deviation"].notna().all()
    again = run(cfg, tmp_path / "again")  # the same seed gives the same numbers (timing aside)
    assert {k: v for k, v in again.items() if k != "ioda_ms_per_step"} == \
        {k: v for k, v in summary.items() if k != "ioda_ms_per_step"}


def test_a_glob_sweep_over_tasks_includes_it_and_the_report_ranks_it(installed_task, tmp_path):
    sweep = tmp_path / "sweep"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(installed_task), *sys.path])}
    done = subprocess.run(
        [sys.executable, "-m", "ioda.bench.app", "-m", "task=glob(*)", "condition=rl",
         "episodes=1", "progress=false", "task.max_steps=20",
         f"hydra.sweep.dir={sweep}", f"cache_dir={tmp_path / 'cache'}"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    tasks = {json.loads(p.read_text())["config"]["task"]["name"] for p in sweep.glob("*/summary.json")}
    assert tasks >= {"line", "nav2d", "pour"} and not list(sweep.glob("*/error.json"))
    assert report_main([str(sweep)]) == 0  # in this process, where the task is registered
    report = (sweep / "report" / "report.md").read_text()
    assert "## line" in report and "final_distance" in report


LINE_SOURCE = r"package 'ioda-line' \(entry point line = ioda_line\)"


@pytest.mark.filterwarnings("ignore::ioda.core.plugins.PluginWarning")
@pytest.mark.parametrize("attribute", ["main_metric", "lower_is_better", "default_user", "conf_dir"])
def test_a_task_missing_a_required_attribute_is_refused_naming_its_package(tmp_path, monkeypatch,
                                                                           attribute):
    install_line(tmp_path / "site", monkeypatch, drop=attribute)
    try:
        with pytest.warns(plugins.PluginWarning, match=f"{LINE_SOURCE}.*missing.*{attribute}"):
            assert set(ioda.registry("task")) == {"lander", "nav2d", "pour"}  # the others still register
        with pytest.raises(ioda.IODAError, match=f"task 'line' from {LINE_SOURCE} does not meet the task "
                                                 f"contract: missing class attribute\\(s\\) {attribute}"):
            ioda.get_plugin("task", "line")
        register_plugin_configs()  # what ioda-bench does first: it leaves the broken task out
    finally:
        sys.modules.pop("ioda_line", None)
        plugins._pm = None


@pytest.mark.filterwarnings("ignore::ioda.core.plugins.PluginWarning")
@pytest.mark.parametrize(("task_yaml", "problem"), [
    ("steps: 40\n", "task.yaml does not declare max_steps"),
    ("- max_steps\n", "task.yaml must hold a mapping"),
    ("max_steps: 40\nname: line\n", "must not declare 'name'"),
])
def test_a_task_whose_config_folder_is_incomplete_is_refused(tmp_path, monkeypatch, task_yaml, problem):
    install_line(tmp_path / "site", monkeypatch, task_yaml=task_yaml)
    try:
        with pytest.raises(ioda.IODAError, match=f"{LINE_SOURCE} does not meet the task contract.*{problem}"):
            ioda.get_plugin("task", "line")
    finally:
        sys.modules.pop("ioda_line", None)
        plugins._pm = None


def bench(cwd, site, *args, multirun: bool = False) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), *sys.path])}
    return subprocess.run([sys.executable, "-m", "ioda.bench.app", *(["-m"] if multirun else []),
                           "progress=false", "condition=rl", "episodes=1", f"cache_dir={cwd / 'cache'}",
                           *args],
                          capture_output=True, text=True, timeout=600, cwd=cwd, env=env)


def test_a_broken_task_package_and_a_key_one_task_lacks_fail_only_their_own_part(tmp_path, monkeypatch):
    """``ioda-bench`` with a broken third-party task installed: the other tasks run.

    In one sweep over every task: the broken task is left out with a warning naming its
    package and its missing attribute; ``task.variant`` (nav2d's key, which pour and lander
    lack) fails their jobs with an error naming the key; nav2d's job runs.
    """
    site = install_line(tmp_path / "site", monkeypatch, drop="default_user")
    sweep = tmp_path / "sweep"
    done = bench(tmp_path, site, "task=glob(*)", "task.variant=return", "task.max_steps=5",
                 f"hydra.sweep.dir={sweep}", multirun=True)
    assert done.returncode == 1  # a job failed: the sweep says so, after every job ran
    assert "PluginWarning" in done.stderr and "ioda-line" in done.stderr and "default_user" in done.stderr
    ran = {json.loads(p.read_text())["config"]["task"]["name"] for p in sweep.glob("*/summary.json")}
    errors = [json.loads(p.read_text()) for p in sweep.glob("*/error.json")]
    assert ran == {"nav2d"} and len(errors) == 2  # no job of the broken task
    messages = sorted(json.dumps(e) for e in errors)
    assert "task 'lander' has no key(s) 'variant'; its keys: level, policy_seed" in messages[0]
    assert "task 'pour' has no key(s) 'variant'; its keys: n_beads, max_steps" in messages[1]
    sys.modules.pop("ioda_line", None)
