"""The lander env: gymnasium's LunarLander on flat ground, with the user's target."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ioda
from ioda.tasks.lander import ENV_ID
from ioda.tasks.lander.env import SCALE, VIEWPORT_H, LanderEnv, to_world_x


def test_the_registered_env_passes_gymnasiums_checker():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    assert isinstance(env.unwrapped, LanderEnv)
    check_env(env.unwrapped)


def test_the_same_seed_gives_the_same_start_and_flat_ground_at_the_pads_height():
    a, b = LanderEnv(), LanderEnv()
    obs_a, _ = a.reset(seed=3)
    obs_b, _ = b.reset(seed=3)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert not np.array_equal(obs_a, a.reset(seed=4)[0])
    heights = {round(v[1], 6) for fixture in a.moon.fixtures for v in fixture.shape.vertices}
    assert heights == {0.0, round(a.helipad_y, 6)}  # the world's floor and the flat ground


def test_gymnasiums_hills_stay_when_flat_is_off():
    env = LanderEnv(flat=False)
    env.reset(seed=3)
    heights = {round(v[1], 6) for fixture in env.moon.fixtures for v in fixture.shape.vertices}
    assert len(heights) > 3


def test_the_target_is_a_reset_option_and_a_bad_one_names_the_range():
    env = LanderEnv()
    assert env.reset(seed=0, options={"target": -0.6})[1]["target"] == -0.6
    assert env.reset(seed=0)[1]["target"] == 0.0
    with pytest.raises(ioda.IODAError, match=r"\[-0.95, 0.95\].*got 2.0"):
        env.reset(options={"target": 2.0})
    with pytest.raises(ioda.IODAError, match="only 'target'.*'goal'"):
        env.reset(options={"goal": 0.1})


def test_falling_with_the_engines_off_crashes_and_a_crash_is_in_info():
    env = LanderEnv()
    env.reset(seed=0)
    for _ in range(400):
        _, reward, terminated, _, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        assert info["main_power"] == 0.0
        if terminated:
            break
    assert terminated and info["crashed"] and not info["landed"] and reward == -100


def test_full_throttle_is_reported_as_main_power():
    env = LanderEnv()
    env.reset(seed=0)
    assert env.step(np.array([1.0, 0.0], dtype=np.float32))[4]["main_power"] == 1.0
    assert env.step(np.array([0.0, 0.0], dtype=np.float32))[4]["main_power"] == 0.0


def test_render_draws_the_target_as_a_green_flag_where_it_lies():
    env = LanderEnv(render_mode="rgb_array")
    env.reset(seed=0, options={"target": 0.5})
    frame = env.render()
    col = int(round(to_world_x(0.5) * SCALE))
    ground = VIEWPORT_H - int(round(env.helipad_y * SCALE))
    assert tuple(frame[ground - 10, col]) == (40, 200, 60)
    assert tuple(frame[ground - 10, int(round(to_world_x(-0.5) * SCALE))]) != (40, 200, 60)
