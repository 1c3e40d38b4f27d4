"""`--help` of ioda-bench and ioda-play: the app's options, its own groups, the composed config."""

import subprocess
import sys

import pytest


def help_of(module: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, "--help", *args], capture_output=True,
                          text=True, timeout=120)


def test_bench_help_lists_its_groups_and_the_config_the_overrides_compose():
    out = help_of("ioda.bench.app", "task=pour", "detector=knn")
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "== The app's own options ==" in text and "resume=true" in text
    groups = text.split("== Config groups (group=option) ==")[1].split("== This run's config")[0]
    assert "detector: always, deep_svdd, iforest, knn, never, pyod" in groups
    assert "task: nav2d, pour" in groups
    assert "device:" not in groups and "study:" not in groups  # ioda-play's groups
    config = text.split("== This run's config")[1]
    assert "n_beads: 200" in config and "name: knn" in config
    assert "\nhydra:" not in config


def test_play_help_adds_its_own_groups():
    out = help_of("ioda.play.app")
    assert out.returncode == 0, out.stderr
    assert "device: gamepad, keyboard, scripted" in out.stdout
    assert "== Keys ==" in out.stdout


@pytest.mark.parametrize("bad", ["detector=nope", "episodez=3"])
def test_help_with_an_override_that_does_not_compose_names_it(bad):
    out = help_of("ioda.bench.app", bad)
    assert out.returncode == 1
    assert bad.split("=")[0] in out.stderr
    assert "Traceback" not in out.stderr
