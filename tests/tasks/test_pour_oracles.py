"""The pour task's ground truth: the tilt and behaviour oracles, the paper's measures, and
the distance detectors on a tilted cup."""

from __future__ import annotations

import numpy as np
import pytest

import ioda
from ioda.tasks.pour import POLICY_SEEDS, history_path

CARRY_HISTORY = history_path(0)


def test_the_tilt_oracle_and_flag_rates():
    from ioda.tasks.pour.oracle import flag_rates, max_roll, tilted_beyond

    history = ioda.History.load(CARRY_HISTORY)
    limit = max_roll(history)
    assert 0 < limit < np.radians(10)
    states = np.repeat(history.states[:1], 4, axis=0)
    states[:, 3] = [0.0, limit / 2, 2 * limit, -np.radians(90)]
    np.testing.assert_array_equal(tilted_beyond(states, limit), [False, False, True, True])
    assert flag_rates([True, True, False, False], [True, False, True, False]) == (0.5, 0.5)
    tpr, fpr = flag_rates([True, False], [True, True])
    assert tpr == 0.5 and np.isnan(fpr)


@pytest.mark.parametrize("seed", POLICY_SEEDS)
def test_the_behaviour_oracle_is_quiet_on_d_and_fires_on_a_pouring_cup(seed):
    from ioda.core.policy_files import load_sac_actor
    from ioda.tasks.pour import policy_path
    from ioda.tasks.pour.oracle import BehaviourOracle

    policy = load_sac_actor(policy_path(seed))
    history = ioda.History.load(history_path(seed))
    oracle = BehaviourOracle(history, policy)
    assert not oracle(history.states).any()
    tilted = history.states[history.episode_ids == 0].copy()
    tilted[:, 3], tilted[:, 7] = np.radians(90), 0.5
    assert oracle(tilted).mean() > 0.5
    with pytest.raises(ValueError, match="task.oracle_tol=0"):
        BehaviourOracle(history, policy, tol=0)


def test_measures_of_the_papers_patterns():
    from ioda.tasks.pour import measures

    assert measures.flowers_watered([68, 40, 10, 0, 200]) == 3
    assert measures.top_two_share([68] * 5) == pytest.approx(0.4)
    assert measures.top_two_share([0, 150, 0, 10, 0]) == 1.0
    assert np.isnan(measures.top_two_share([0] * 5))
    path = np.stack([np.linspace(-0.5, 0.5, 21), np.zeros(21), np.full(21, 0.3)], axis=1)
    toward_user = path + [0.0, -0.1, 0.0]
    away = path + [0.0, 0.1, 0.0]
    assert measures.away_from_user(toward_user) == 0.0
    assert measures.away_from_user(away) == pytest.approx(0.1)
    assert measures.phase_deviation(path, path) == pytest.approx(0.0)
    stopped = np.vstack([path[:5], np.repeat(path[5:6], 10, axis=0), path[5:]])  # waits on the path
    assert measures.path_deviation(stopped, path) == pytest.approx(0.0, abs=1e-9)
    assert measures.phase_deviation(stopped, path) > 0.1
    assert measures.path_deviation(away, path) == pytest.approx(0.1)


def test_distance_detectors_flag_a_tilted_cup():
    history = ioda.History.load(CARRY_HISTORY)
    tilted = np.repeat(history.states[20:21], 3, axis=0)
    tilted[:, 3] = np.radians([45.0, 90.0, 120.0])
    for name in ("knn", "deep_svdd"):
        detector = ioda.create("detector", name).fit(history.states)
        assert detector.predict(tilted).all(), name
