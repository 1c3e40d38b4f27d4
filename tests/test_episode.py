"""ioda.run_episode: the one episode loop (user acts, controller acts, env steps, record)."""

import numpy as np
import pytest

import ioda


class Right(ioda.User):
    def act(self, obs, info):
        return np.array([0.5])


def test_an_episode_of_one_step_is_run_and_summarised(line_env):
    """Mutations: `max_steps < 1` as `< 2`; the summary's `ood_fraction` and
    `stopped_fraction` of a recorded episode replaced by NaN."""
    episode = ioda.run_episode(line_env(), Right(), 1, seed=0)
    assert episode.steps == 1 and episode.end == "max_steps"
    np.testing.assert_allclose(episode.observations[-1], [0.05, 0.025])
    summary = episode.summary()
    assert summary["steps"] == 1
    assert summary["ood_fraction"] == 0.0 and summary["stopped_fraction"] == 0.0


def test_a_user_that_is_not_an_ioda_user_is_refused_by_name(line_env):
    class Plain:  # act alone, as a reader might write it: no reset, no observe
        def act(self, obs, info):
            return np.array([0.5])

    with pytest.raises(ioda.IODAError, match="subclasses ioda.User.*got Plain"):
        ioda.run_episode(line_env(), Plain(), 1, seed=0)
