"""The arm's kinematics agree with what Reacher-v5 observes."""

import gymnasium as gym
import numpy as np

from ioda_reacher import arm


def random_observations(n=30, seed=0):
    env = gym.make(arm.ENV_ID)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(n):
        obs, *_ = env.step(env.action_space.sample())
        out.append(obs)
    return np.array(out)


def test_fingertip_matches_the_observed_offset_to_the_target():
    obs = random_observations()
    tip = arm.fingertip(arm.angles(obs))
    np.testing.assert_allclose(tip - obs[:, arm.TARGET], obs[:, arm.TIP_TO_TARGET], atol=1e-5)


def test_fingertip_velocity_matches_its_finite_difference():
    obs = random_observations()
    tip = arm.fingertip(arm.angles(obs))
    finite = (tip[1:] - tip[:-1]) / arm.DT
    mid = (arm.fingertip_velocity(obs[1:]) + arm.fingertip_velocity(obs[:-1])) / 2
    err = np.linalg.norm(finite - mid, axis=1)
    assert np.median(err) < 0.1 * np.median(np.linalg.norm(finite, axis=1))


def test_receding_speed_is_the_rate_of_change_of_the_distance():
    obs = random_observations()
    finite = np.diff(arm.distance(obs)) / arm.DT
    mid = (arm.receding_speed(obs[1:]) + arm.receding_speed(obs[:-1])) / 2
    assert np.corrcoef(finite, mid)[0, 1] > 0.95
