"""Every registered detector, metric and search runs a pour trial through ioda-bench.

One test id per plugin (``detector-knn``, ``metric-learned``, ...), each built with the
fast settings the plugin declares (its ``test_params``), so a newly registered plugin is
tried the moment it is installed, with no special case here.
"""

from __future__ import annotations

import csv

import pytest

import ioda
from ioda.bench.app import run
from ioda.bench.compose import compose

PLUGINS = [(kind, name) for kind in ("detector", "metric", "search") for name in ioda.registry(kind)]
TRIAL = ["task=pour", "condition=ioda", "task.n_beads=0", "task.max_steps=25", "task.settle_s=0.05",
         "task.history_rollouts=30", "episodes=1", "progress=false", "detector=knn"]
# iforest and HBOS-like scorers rate one feature far out of range like the most extreme
# training value, so they may never flag the pour; the distance detectors must.
MUST_FLAG = {"knn", "deep_svdd"}


def hydra_value(value) -> str:
    """``value`` as a Hydra override writes it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, list | tuple):
        return "[" + ",".join(hydra_value(v) for v in value) + "]"
    return str(value)


def test_hydra_values_are_written_as_overrides():
    assert [hydra_value(v) for v in (True, None, 3, 0.5, (64, 32), "KNN")] == [
        "true", "null", "3", "0.5", "[64,32]", "KNN"]


@pytest.mark.parametrize(("kind", "name"), PLUGINS, ids=[f"{k}-{n}" for k, n in PLUGINS])
def test_each_registered_plugin_runs_a_pour_trial(tmp_path, kind, name):
    # Callables (a monitor's probe policy or critic) are not config values: the run hands
    # the task's own policy and critic to the detector instead.
    params = {k: v for k, v in ioda.get_plugin(kind, name).test_params.items() if not callable(v)}
    overrides = [*TRIAL, f"cache_dir={tmp_path / 'cache'}", f"{kind}={name}",
                 *(f"{kind}.{key}={hydra_value(value)}" for key, value in params.items())]
    summary = run(compose("config", overrides), tmp_path / "out")
    assert summary["errors"] == 0 and 0 <= summary["ood_fraction"] <= 1
    with open(tmp_path / "out" / "results.csv") as f:
        (row,) = csv.DictReader(f)
    assert row[kind] == name and row["error"] == ""
    if kind != "detector" or name in MUST_FLAG:
        # By 25 steps the user has rolled the cup far past anything in D.
        assert summary["ood_fraction"] > 0
