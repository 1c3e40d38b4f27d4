"""The reacher task is found by name once installed, and its configs compose and are checked."""

import ioda
import pytest
from hydra.errors import ConfigCompositionException
from ioda.bench.app import run
from ioda.bench.configs import user_factory

from ioda_reacher.task import Reacher
from ioda_reacher.users import ShoulderUser


def test_reacher_is_registered_by_its_entry_point():
    assert ioda.registry("task")["reacher"] is Reacher


def test_the_task_node_selects_its_own_user(cfg_of):
    cfg = cfg_of()
    assert cfg.task.name == "reacher" and cfg.task.max_steps == 50
    assert cfg.user.name == "reacher_shoulder" and cfg.user.task == "reacher"
    user = user_factory(cfg)(rng=None)
    assert isinstance(user, ShoulderUser) and user.gain == cfg.user.gain


def test_a_user_parameter_override_reaches_the_user(cfg_of):
    user = user_factory(cfg_of("user.lag_steps=3", "user.noise=0.2"))()
    assert (user.lag_steps, user.noise) == (3, 0.2)


def test_a_bad_user_key_is_a_hydra_error(cfg_of):
    with pytest.raises(ConfigCompositionException, match="gainz"):
        cfg_of("user.gainz=2")


def test_a_task_key_typo_is_a_hydra_error(cfg_of):
    with pytest.raises(ConfigCompositionException, match="max_stepz"):
        cfg_of("task.max_stepz=10")


def test_another_tasks_user_is_refused_naming_the_reacher_users(cfg_of, tmp_path):
    with pytest.raises(ioda.IODAError, match="reacher users: reacher_shoulder"):
        run(cfg_of("user=x_position"), tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("override", "message"), [
    ("task.max_steps=0", "task.max_steps=0 must be a positive integer"),
    ("task.success_radius=-1", r"task.success_radius=-1 must be a number >= 0 \(m\)"),
    ("task.stop_speed=fast", "task.stop_speed='fast' must be a number >= 0"),
    ("task.history_rollouts=0", "task.history_rollouts=0 must be a positive integer or null"),
])
def test_bad_task_values_fail_in_setup_naming_the_value(cfg_of, override, message):
    with pytest.raises(ioda.IODAError, match=message):
        Reacher().setup(cfg_of(override).task)


def test_a_missing_policy_names_the_command_that_creates_it(cfg_of, tmp_path):
    with pytest.raises(ioda.IODAError, match="python -m ioda_reacher.train"):
        Reacher().setup(cfg_of(f"task.policy={tmp_path / 'none.zip'}").task)


def test_a_history_of_another_task_is_refused(cfg_of, tmp_path):
    import numpy as np

    path = ioda.History(np.zeros((10, 4)), next_states=np.zeros((10, 4)),
                        actions=np.zeros((10, 2))).save(tmp_path / "h.npz")
    with pytest.raises(ioda.IODAError, match="Reacher-v5 states \\(dimension 10\\)"):
        Reacher().setup(cfg_of(f"task.history={path}").task)
