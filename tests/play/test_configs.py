"""The ioda-play config: every device, view and study protocol composes; bad protocols name the key."""

from importlib.resources import files

import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from ioda.core.errors import IODAError
from ioda.play.devices import Device
from ioda.play.study import Protocol
from ioda.play.views import View

STUDIES = sorted(p.name.removesuffix(".yaml") for p in (files("ioda.conf") / "study").iterdir()
                 if p.name.endswith(".yaml"))


@pytest.mark.parametrize("device", ["keyboard", "gamepad", "scripted"])
def test_every_device_option_instantiates(compose_play, device):
    assert isinstance(instantiate(compose_play(f"device={device}").device), Device)


@pytest.mark.parametrize("task", ["nav2d", "pour"])
def test_each_task_gets_its_own_view(compose_play, task):
    view = instantiate(compose_play(f"task={task}").view)
    assert isinstance(view, View) and type(view) is not View


def test_the_pour_view_draws_the_pour_tasks_bin_target(compose_play):
    from ioda.tasks.pour.model import BIN_TARGET_G

    assert instantiate(compose_play("task=pour").view).target_g == BIN_TARGET_G


def test_a_tasks_own_view_yaml_becomes_its_view_option(tmp_path, monkeypatch):
    from hydra.core.config_store import ConfigStore

    from ioda.bench import configs

    conf = tmp_path / "conf"
    (conf / "user").mkdir(parents=True)
    (conf / "task.yaml").write_text("max_steps: 5\n")
    (conf / "user" / "fake_user.yaml").write_text("_target_: ioda.User\n")
    (conf / "view.yaml").write_text("_target_: ioda.play.views.View\n")

    class Fake:
        conf_dir = conf
        default_user = "fake_user"

    monkeypatch.setattr(configs, "registry", lambda kind: {"fake_task": Fake} if kind == "task" else {})
    repo = ConfigStore.instance().repo
    try:
        configs.register_plugin_configs()
        assert repo["view"]["fake_task.yaml"].node._target_ == "ioda.play.views.View"
    finally:  # leave no fake task behind for the tests that list the task group
        for group, name in (("task", "fake_task"), ("user", "fake_user"), ("view", "fake_task")):
            repo.get(group, {}).pop(f"{name}.yaml", None)


@pytest.mark.parametrize("study", STUDIES)
def test_every_study_protocol_composes_with_its_task_and_reads(compose_play, study):
    cfg = compose_play(f"+study={study}", "participant=0")
    protocol = Protocol.from_cfg(cfg.study)
    assert protocol.task == cfg.task.name and protocol.questions
    assert cfg.window.overlay == "participant"  # the participant is blind to the condition


def test_the_paper_protocol_is_the_papers_procedure(compose_play):
    protocol = Protocol.from_cfg(compose_play("+study=paper_pour", "participant=0").study)
    assert protocol.conditions == ["rl", "stop", "ioda"] and protocol.order == "permutation"
    assert protocol.practice_seconds == 180 and protocol.practice_task == {"n_beads": 0}
    assert protocol.familiarization == [0, 1, 2]
    assert [q.id for q in protocol.questions] == ["expectation", "surprise"]


@pytest.mark.parametrize(("change", "message"), [
    ({"conditions": ["rl", "fast"]}, "distinct conditions from rl, stop, ioda"),
    ({"order": "random"}, "study.order='random' is unknown"),
    ({"practice": {"seconds": -1}}, "practice.seconds must be a finite number >= 0, got -1"),
    ({"familiarization": {"episodes": [0], "history": "mine"}}, "history='mine' is unknown"),
    ({"questions": {"scale": 5, "items": [{"id": "a b", "text": "?"}]}}, "question id 'a b'"),
    ({"colour": "red"}, "unknown keys \\['colour'\\]"),
])
def test_a_bad_protocol_is_refused_naming_the_key(compose_play, change, message):
    node = compose_play("+study=demo_nav2d", "participant=0").study
    OmegaConf.set_struct(node, False)  # a protocol file may hold any key; the check names it
    node = OmegaConf.merge(node, change)
    with pytest.raises(IODAError, match=message):
        Protocol.from_cfg(node)
