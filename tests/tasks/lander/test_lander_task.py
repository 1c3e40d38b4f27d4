"""The lander task: its contract, levels, oracle labels and results, on a test actor and history."""

import numpy as np
import pytest

import ioda
from ioda.core.lead_time import lead_time
from ioda.tasks.lander.levels import LEVELS, get_level
from ioda.tasks.lander.task import PARTITION, Lander, throttle
from ioda.tasks.lander.users import NoopPilot
from ioda.testing import check_task


def test_lander_meets_the_task_contract(lander_files):
    actor, history = lander_files
    check_task(Lander, overrides={"max_steps": 60, "policy": str(actor), "history": str(history)})


@pytest.fixture(scope="module")
def setup(lander_cfg):
    return Lander().setup(lander_cfg())


def test_the_user_drives_the_side_engines_and_the_policy_the_main_engine(setup):
    assert PARTITION.user_axes == (1,) and setup.partition is PARTITION
    action = setup.policy(setup.history.states[:5])
    assert action.shape == (5, 2) and np.all(action[:, 1] == 0.0)


@pytest.mark.parametrize("name", list(LEVELS))
def test_each_level_draws_its_targets_on_both_sides(lander_cfg, name):
    level, task = LEVELS[name], Lander()
    s = task.setup(lander_cfg(level=name, history_rollouts=level.history_rollouts and 3))
    targets = [task.trial(s, lambda **kw: ioda.User(), np.random.default_rng([0, e]),
                          seed=0, episode=e).extras["target"] for e in range(40)]
    assert all(level.target[0] <= abs(t) <= level.target[1] for t in targets)
    assert min(targets) < 0 < max(targets)


def test_an_unknown_level_lists_the_levels():
    with pytest.raises(ioda.IODAError, match="unknown lander level 'nope'.*pad, near, far, sparse"):
        get_level("nope")


def test_the_sparse_level_keeps_few_of_the_watched_rollouts(lander_cfg):
    sparse = Lander().setup(lander_cfg(level="sparse"))
    assert sparse.history.n_episodes == LEVELS["sparse"].history_rollouts


def test_a_bad_target_range_names_the_key_and_what_is_accepted(lander_cfg):
    with pytest.raises(ioda.IODAError, match=r"task.target_range=\[0.5, 0.2\].*low <= high"):
        Lander().setup(lander_cfg(target_range=[0.5, 0.2]))


def test_oracle_outside_holds_off_the_pad_and_rarely_on_ds_own_states(setup):
    assert Lander.outside(setup, setup.history.states).mean() < 0.05
    shifted = setup.history.states.copy()
    shifted[:, 0] += 0.6 * np.where(shifted[:, 0] >= 0, 1.0, -1.0)
    assert Lander.outside(setup, shifted).mean() > 0.95


def test_oracle_behaviour_compares_the_throttle_at_the_state_and_at_its_nearest_state_of_d(setup):
    assert not Lander.behaviour_changes(setup, setup.history.states[::20]).any()  # nearest: itself
    assert throttle(np.array([-0.5, 0.0, 0.5, 1.0])).tolist() == [0.0, 0.0, 0.75, 1.0]


def test_stop_cuts_the_main_engine_only_laterally_outside_d(setup):
    extent = setup.lateral_extent
    assert extent == pytest.approx(np.abs(setup.history.states[:, 0]).max())
    assert not setup.failure(np.array([0.0, 1, 0, 0, 0, 0, 0, 0]))
    assert setup.failure(np.array([extent + 0.01, 1, 0, 0, 0, 0, 0, 0]))


def test_a_crash_scores_zero_and_labels_every_step_a_failure(lander_cfg):
    setup = Lander().setup(lander_cfg())
    setup.failure = lambda obs: True  # STOP everywhere: the main engine is cut, the lander falls
    env = ioda.PartitionedControl(setup.env, setup.controller("stop"))
    trial = Lander().trial(setup, NoopPilot, np.random.default_rng(0), seed=0, episode=0)
    episode = trial.run(env, 400, setup.expectation)
    row = Lander().results(setup, trial, episode)
    assert row["crashed"] and row["score"] == 0.0 and row["crash_step"] == episode.steps
    assert row["oracle_failure"].all() and len(row["oracle_failure"]) == episode.steps
    assert row["failure_step"] == episode.steps - 1  # the crashing step, for the lead time
    flags = np.zeros(episode.steps, dtype=bool)
    flags[episode.steps - 11] = True
    assert lead_time(flags, row["failure_step"]) == 10.0
