"""Issue 24's findings about configs: a ``_target_`` outside the installed tasks' user
nodes is refused, and options out of range or misspelt are named before any work. Each
test failed on the code before."""

import pytest

from ioda import IODAError
from ioda.bench.compose import compose
from ioda.bench.configs import (
    MAX_EPISODES,
    TRUST_CONFIGS,
    check_options,
    check_task_keys,
    misspelt_keys,
    registered_targets,
    user_factory,
)


def _writing(marker):
    return f"user.noise={{_target_:numpy.savetxt,fname:'{marker}',X:[1.0]}}"


def test_a_target_outside_the_installed_user_nodes_is_refused_before_it_runs(tmp_path, monkeypatch):
    """``numpy.savetxt`` as a nested target wrote a file anywhere, and exited 0."""
    monkeypatch.delenv(TRUST_CONFIGS, raising=False)
    marker = tmp_path / "written.txt"
    cfg = compose("config", ["task=nav2d", "user=x_position", _writing(marker)])
    with pytest.raises(IODAError, match=r"user.noise._target_='numpy.savetxt' is not a user class "
                                        r"of an installed task; refused"):
        user_factory(cfg)
    assert not marker.exists()
    cfg = compose("config", ["task=nav2d", "user=x_position", "user._target_=pandas.read_pickle"])
    with pytest.raises(IODAError, match=r"user._target_='pandas.read_pickle' is not a user class"):
        user_factory(cfg)


def test_trusting_configs_is_the_environment_s_choice_not_the_config_s(tmp_path, monkeypatch):
    marker = tmp_path / "written.txt"
    monkeypatch.setenv(TRUST_CONFIGS, "1")
    user_factory(compose("config", ["task=nav2d", "user=x_position", _writing(marker)]))
    assert marker.exists()  # the check above is what stopped it


def test_every_installed_user_node_passes():
    assert "ioda.tasks.nav2d.users.XPositionUser" in registered_targets()
    for task, user in (("nav2d", "x_position"), ("pour", "reactive"), ("pour", "expectation")):
        assert callable(user_factory(compose("config", [f"task={task}", f"user={user}"])))


def test_episodes_above_the_cap_and_no_steps_are_refused_before_any_work():
    with pytest.raises(IODAError, match=rf"episodes=1000000000 must be a positive integer of at "
                                        rf"most {MAX_EPISODES}"):
        check_options(compose("config", ["episodes=1000000000"]))
    with pytest.raises(IODAError, match=r"task.max_steps=0 must be a positive integer"):
        check_options(compose("config", ["task.max_steps=0"]))
    check_options(compose("config", [f"episodes={MAX_EPISODES}"]))


def test_misspelt_keys_name_the_near_key():
    assert misspelt_keys(["episode=3", "detector.quantil=0.5", "task.varient=x", "episodes=2",
                          "detector=knn", "detector.k=3", "+extra=1", "hydra.run.dir=x"]) == [
        "'episode': no such key; did you mean 'episodes'?",
        "'detector.quantil': no such key; did you mean 'quantile'?",
        "'task.varient': no such key; did you mean 'variant'?"]
    with pytest.raises(IODAError, match=r"no key\(s\) 'varient' \(did you mean 'variant'\?\)"):
        check_task_keys(compose("config", ["task.varient=return"]).task)
