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


def test_a_task_value_of_the_wrong_type_is_a_hydra_error(cfg_of):
    with pytest.raises(ConfigCompositionException, match="task.stop_speed=fast"):
        cfg_of("task.stop_speed=fast")


def test_a_task_key_typo_fails_the_job_before_any_work(cfg_of, tmp_path):
    with pytest.raises(ioda.IODAError, match="task 'reacher' has no key\\(s\\) 'max_stepz' \\(did "
                                             "you mean 'max_steps'\\?\\); its keys: "
                                             "max_steps, success_radius"):
        run(cfg_of("task.max_stepz=10"), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_another_tasks_user_is_refused_naming_the_reacher_users(cfg_of, tmp_path):
    with pytest.raises(ioda.IODAError, match="reacher users: reacher_shoulder"):
        run(cfg_of("user=x_position"), tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("override", "message"), [
    ("task.max_steps=0", "task.max_steps must be an integer >= 1, got 0"),
    ("task.success_radius=-1", "task.success_radius must be a finite number >= 0, got -1.0"),
    ("task.stop_speed=-0.5", "task.stop_speed must be a finite number >= 0, got -0.5"),
    ("task.history_rollouts=0", r"task.history_rollouts.* must be an integer >= 1, got 0"),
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
