"""The pour task's simulated users: when and where they pour, their lag, noise and limits."""

from __future__ import annotations

import numpy as np
import pytest

import ioda
from ioda.core.controller import Controller
from ioda.tasks.pour.env import PourEnv
from ioda.tasks.pour.model import BED_GOAL
from ioda.tasks.pour.task import PARTITION, Pour, PourSetup
from ioda.tasks.pour.users import ExpectationUser, ReactiveUser


class StillPolicy:
    """The robot holds the cup where it is (all velocities zero)."""

    def __call__(self, obs):
        return np.zeros(4)


def pour_in_place(user, n_beads=60, steps=60, x=0.0):
    """Hold the cup still over ``x`` while ``user`` rolls the wrist; the trial's result."""
    env = PourEnv(n_beads=n_beads, task="bed", max_steps=steps + 20)
    env.reset(seed=0)
    original = env.reset

    def reset(**kwargs):
        return original(**{**kwargs, "options": {"start": (x, 0.0, 0.3), "goal": BED_GOAL}})

    env.reset = reset
    controller = Controller(StillPolicy(), PARTITION, "rl")
    record = ioda.run_episode(ioda.PartitionedControl(env, controller), user, steps, seed=0)
    setup = PourSetup(env=env, policy=StillPolicy(), history=None, partition=PARTITION,
                      max_steps=steps, settle_s=0.5)
    trial = ioda.Trial(user=user)
    return {**record.summary(), **Pour().results(setup, trial, record)}, env


@pytest.mark.parametrize("tip", [1.0, -1.0])
def test_reactive_user_pours_into_the_bin_it_is_over_and_rolls_back(tip):
    user = ReactiveUser(tip=tip, lag_steps=2)
    result, env = pour_in_place(user, x=0.0, steps=130)
    assert result["bin_3_g"] >= 40  # the middle bin, the one under the cup
    assert result["bin_3_g"] == max(result[f"bin_{i}_g"] for i in range(1, 6))
    assert 2 in user.poured_bins
    # Having poured, it rolled back below where beads flowed.
    assert tip * result["roll_deg"][-1] < user.flow_deg - 5


def test_expectation_user_pours_at_its_planned_time_and_returns_to_level():
    user = ExpectationUser([1.5], pour_deg=92.0, pour_s=0.5)
    result, _ = pour_in_place(user, steps=70)
    roll = result["roll_deg"]
    assert roll[:5].max() < 25  # still near level at the start
    assert roll[25:40].max() > 80  # at the pour angle around t = 1.5 s
    assert abs(roll[-1]) < 10  # back to level afterwards
    assert result["bin_3_g"] >= 20


def test_users_delay_and_noise_change_the_command():
    obs = np.zeros(8)
    info = {"cup_pos": np.array([-0.4, 0.0, 0.3]), "bin_mass_g": np.zeros(5),
            "scale_g": np.zeros(5), "spilling": False, "beads_in_cup": 200}
    late = ReactiveUser(lag_steps=3)
    assert late.act(obs, info)[0] > 0  # over the first bin: rolls toward the pour
    far = {**info, "cup_pos": np.array([0.3, 0.0, 0.3])}
    assert late.act(obs, far)[0] > 0  # it has not yet seen the cup move on
    for _ in range(3):
        late.act(obs, far)
    assert late.pouring is False and late.poured_bins == [0]  # now it has: bin done
    noisy = [ExpectationUser([2.0], noise=0.3, rng=np.random.default_rng(i)).act(obs, info)[0]
             for i in range(5)]
    assert np.std(noisy) > 0.05
    with pytest.raises(ValueError, match="lag_steps"):
        ReactiveUser(lag_steps=-1)
    with pytest.raises(ValueError, match="reading"):
        ReactiveUser(reading="eyes")


def info_at(x, in_cup=200, bins=None):
    """What a user sees with the cup at ``x`` (no physics)."""
    return {"cup_pos": np.array([x, 0.0, 0.3]), "bin_mass_g": np.zeros(5) if bins is None else bins,
            "scale_g": np.zeros(5), "spilling": False, "beads_in_cup": in_cup}


def drive(user, xs, roll0=0.0):
    """Feed ``user`` a cup at each x of ``xs``; the roll integrates its commands (deg per step)."""
    from ioda.tasks.pour.users import STEP_DEG

    user.reset()
    roll, rolls = roll0, []
    for x in xs:
        obs = np.zeros(8)
        obs[3] = np.radians(roll)
        roll += STEP_DEG * float(user.act(obs, info_at(x))[0])
        rolls.append(roll)
    return np.array(rolls)


@pytest.mark.parametrize("cap", [45.0, 70.0])
def test_the_level_caps_the_roll_the_user_drives(cap):
    user = ReactiveUser(max_roll_deg=cap, lag_steps=4)
    result, _ = pour_in_place(user, x=0.0, steps=60)
    assert np.abs(result["roll_deg"]).max() <= cap + 5.0  # the wrist servo lags a few degrees
    assert result["beads_in_cup"] == 60  # beads leave only past about 80 deg
    uncapped = drive(ReactiveUser(lag_steps=4), [0.0] * 60)
    assert uncapped.max() > cap + 5  # the same user without the cap rolls further


def test_a_lagged_user_knows_its_own_commands_and_does_not_overshoot():
    user = ExpectationUser([1.0], pour_deg=60.0, pour_s=1.0, lag_steps=4)
    rolls = drive(user, [-0.5] * 40)
    assert 58.0 <= rolls.max() <= 62.0


def test_the_waiting_user_holds_its_next_pour_until_the_cup_gets_there():
    carry_t, carry_x = np.array([0.0, 4.0]), np.array([-0.5, 0.5])  # 0.25 m/s in the watched carry
    kwargs = {"crossing_times": [1.0, 3.0], "pour_deg": 60.0, "pour_s": 0.4, "carry_t": carry_t,
              "carry_x": carry_x}
    stuck = [-0.5 + 0.25 * min(k * 0.05, 1.0) for k in range(100)]  # the robot stops at 1 s
    waiting = drive(ExpectationUser(wait_for_robot=True, **kwargs), stuck)
    timed = drive(ExpectationUser(**kwargs), stuck)
    assert waiting[10:30].max() > 55 and timed[10:30].max() > 55  # both pour the first flower
    assert timed[50:70].max() > 55  # the timed user pours again at 3 s, over the same spot
    assert waiting[40:].max() < 5  # the waiting one levels the cup and waits
    moving = [-0.5 + 0.25 * k * 0.05 for k in range(100)]
    assert drive(ExpectationUser(wait_for_robot=True, **kwargs), moving)[50:70].max() > 55


def test_the_late_reactive_user_waits_for_the_end_then_pours_any_bin():
    user = ReactiveUser(order="any", start_x=0.35, lag_steps=0)
    assert np.all(drive(user, [0.0] * 10) < 1.0)  # over bin 3, but not yet at the end
    rolls = drive(user, [0.4] * 20)
    assert rolls.max() > 60 and user.current == 4  # over the last bin: pours
    user.act(np.zeros(8), info_at(0.2))  # the robot moved back over bin 4
    assert user.poured_bins == [4]
    user.act(np.zeros(8), info_at(0.2))
    assert user.current == 3  # and it pours there, though the cup passed it before
    with pytest.raises(ValueError, match="order='sideways' is unknown"):
        ReactiveUser(order="sideways")
