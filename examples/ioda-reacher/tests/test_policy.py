"""The shipped policy loads without unpickling and reaches targets; the shipped history is D."""

import pickle

import ioda
import numpy as np
import pytest
from ioda.core.policy_files import load_sac_actor

from ioda_reacher import HISTORY, POLICY, arm
from ioda_reacher.train import final_distances


def refuse(*args, **kwargs):
    raise AssertionError("the policy file was unpickled")


def test_the_shipped_policy_loads_without_unpickling(monkeypatch):
    import cloudpickle

    for module, name in ((pickle, "load"), (pickle, "loads"), (cloudpickle, "load"),
                         (cloudpickle, "loads")):
        monkeypatch.setattr(module, name, refuse)
    actor = load_sac_actor(POLICY)
    assert (actor.obs_dim, actor.action_dim) == (arm.OBS_DIM, arm.ACTION_DIM)
    assert POLICY.stat().st_size < 1_000_000


def test_the_shipped_policy_reaches_targets_a_still_arm_does_not():
    policy = load_sac_actor(POLICY)
    reached = final_distances(policy, episodes=20, seed=123)
    still = final_distances(lambda obs: np.zeros(2), episodes=20, seed=123)
    assert np.median(reached) < 0.02 < 0.05 < np.median(still)


def test_the_shipped_history_holds_whole_reacher_rollouts():
    history = ioda.History.load(HISTORY)
    assert history.dim == arm.OBS_DIM and history.actions.shape[1] == arm.ACTION_DIM
    _, lengths = np.unique(history.episode_ids, return_counts=True)
    assert history.n_episodes >= 100 and set(lengths) == {50}
    within = history.episode_ids[1:] == history.episode_ids[:-1]
    np.testing.assert_array_equal(history.next_states[:-1][within], history.states[1:][within])
    assert HISTORY.stat().st_size < 1_000_000


@pytest.mark.parametrize("rollouts", [1, 3])
def test_history_collection_records_the_policys_own_actions(rollouts):
    from ioda_reacher.history import collect_history

    policy = load_sac_actor(POLICY)
    history = collect_history(policy, rollouts, seed=5, max_steps=10, progress=False)
    assert len(history) == 10 * rollouts and history.n_episodes == rollouts
    np.testing.assert_allclose(history.actions, np.clip(policy(history.states), -1, 1), atol=1e-5)
