"""The lander's pilots: the ideal lateral pilot and Reddy et al.'s noisy, laggy and no-op ones."""

import numpy as np
import pytest

import ioda
from ioda.tasks.lander.env import LanderEnv
from ioda.tasks.lander.users import LateralPilot, NoopPilot, lateral_command

HIGH = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
PAST = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # beyond a target at 0.5


def test_the_ideal_pilot_turns_toward_the_target_and_holds_still_on_the_ground():
    assert lateral_command(HIGH, target=0.5) > 0 > lateral_command(HIGH, target=-0.5)
    assert lateral_command([*HIGH[:6], 1.0, 0.0], target=0.5) == 0.0


@pytest.mark.parametrize("target", [-0.6, 0.6])
def test_the_ideal_pilot_with_a_hovering_main_engine_flies_over_its_target(target):
    env, pilot = LanderEnv(), LateralPilot(target=target)
    obs, _ = env.reset(seed=1, options={"target": target})
    for _ in range(400):  # a hand-written hover: the main engine holds y near 0.4
        main = np.clip(((0.4 - obs[1]) * 0.5 - obs[3] * 0.5) * 20 - 1, -1, 1)
        obs, *_ = env.step(np.array([main, pilot.act(obs)[0]], dtype=np.float32))
    assert abs(obs[0] - target) < 0.1


def test_the_noisy_pilot_replaces_commands_at_random_and_a_seed_repeats_them():
    def commands(epsilon, seed):
        pilot = LateralPilot(target=0.5, epsilon=epsilon, rng=np.random.default_rng(seed))
        return [pilot.act(HIGH)[0] for _ in range(200)]

    ideal = lateral_command(HIGH, 0.5)
    noisy = np.array(commands(0.3, 0))
    assert 0.15 < np.mean(noisy != ideal) < 0.45 and np.all(np.abs(noisy) <= 1)
    assert commands(0.3, 0) == commands(0.3, 0) and commands(0.3, 0) != commands(0.3, 1)
    assert set(commands(0.0, 0)) == {ideal}


def test_the_laggy_pilot_repeats_its_previous_command():
    pilot = LateralPilot(target=0.5, lag=1.0, rng=np.random.default_rng(0))
    first = pilot.act(HIGH)[0]
    assert lateral_command(PAST, 0.5) != first
    assert all(pilot.act(PAST)[0] == first for _ in range(20))  # the state changed; it lags
    pilot.reset()
    assert pilot.act(PAST)[0] == lateral_command(PAST, 0.5)
    half = LateralPilot(target=0.5, lag=0.5, rng=np.random.default_rng(0))
    states = [HIGH, PAST] * 100  # the ideal command flips every step
    commands = [half.act(s)[0] for s in states]
    repeated = np.mean([a == b for a, b in zip(commands, commands[1:], strict=False)])
    assert 0.35 < repeated < 0.65


def test_the_noop_pilot_never_fires_the_side_engines():
    assert NoopPilot(target=0.4).act(HIGH).tolist() == [0.0]


@pytest.mark.parametrize("key,value", [("epsilon", 1.5), ("lag", -0.1), ("gain", 0.0)])
def test_a_bad_pilot_parameter_names_itself_and_its_value(key, value):
    with pytest.raises(ioda.IODAError, match=f"{key}.*{value}"):
        LateralPilot(**{key: value})
