"""`--help` of ioda-bench and ioda-play: the app's options, its own groups, the composed config."""

import subprocess
import sys

import pytest


def help_of(module: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, "--help", *args], capture_output=True,
                          text=True, timeout=120)


def config_of(help_text: str) -> str:
    return help_text.split("== This run's config")[1]


def test_bench_help_lists_its_groups_and_the_config_the_overrides_compose():
    out = help_of("ioda.bench.app", "task=pour", "detector=knn")
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "== The app's own options ==" in text and "resume=true" in text
    groups = text.split("== Config groups (group=option) ==")[1].split("== This run's config")[0]
    assert ("detector: action_spread, always, deep_svdd, iforest, knn, never, pyod, value_gate, "
            "window") in groups
    assert "task: lander, nav2d, pour" in groups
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


@pytest.fixture
def config_dir(tmp_path):
    """A folder of one's own configs, as ``--config-dir`` adds: a study protocol and a preset."""
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "my_pilot.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /task: nav2d\n"
        "study:\n  name: my_pilot\n  task: nav2d\n  conditions: [rl, ioda]\n")
    (tmp_path / "experiment").mkdir()
    (tmp_path / "experiment" / "my_preset.yaml").write_text("# @package _global_\nepisodes: 7\n")
    return tmp_path


def help_in_process(config_name: str, *argv: str) -> str:
    """The app's help text, as ``main`` prints it, without a process of its own."""
    from ioda.bench.configs import BENCH_GROUPS, register_help_resolver, register_plugin_configs
    from ioda.bench.help import app_help

    register_plugin_configs()
    register_help_resolver((*BENCH_GROUPS, "device", "study", "view"))
    return app_help(config_name, ["--help", *argv])


@pytest.mark.parametrize("flags", [["--config-dir", "{dir}"], ["-cd", "{dir}"], ["--config-dir={dir}"]])
def test_help_with_a_config_dir_keeps_the_flag_and_its_value(config_dir, flags):
    flags = [flag.format(dir=config_dir) for flag in flags]
    assert "name: my_pilot" in config_of(help_in_process("play", *flags, "+study=my_pilot"))
    assert "episodes: 7" in config_of(help_in_process("config", *flags, "+experiment=my_preset"))


def test_help_with_another_config_name_or_a_missing_config_dir(tmp_path):
    assert "device:" in config_of(help_in_process("config", "--config-name", "play"))
    with pytest.raises(SystemExit, match="Additional config directory .* not found"):
        help_in_process("config", "--config-dir", str(tmp_path / "none"))
