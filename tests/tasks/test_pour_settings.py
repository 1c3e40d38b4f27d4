"""The pour settings where over-flagging costs, the intervention cost, and the presets that run them."""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from ioda.bench.app import run
from ioda.bench.compose import compose
from ioda.bench.configs import user_factory
from ioda.core.errors import IODAError
from ioda.tasks.pour.model import build_xml
from ioda.tasks.pour.oracle import intervention_cost
from ioda.tasks.pour.users import ExpectationUser, ReactiveUser

UPRIGHT_USERS = ("expectation_upright", "reactive_upright")


@pytest.fixture
def cfg_of(tmp_path):
    def make(*overrides):
        return compose("config", ["task=pour", f"cache_dir={tmp_path / 'cache'}", *overrides])

    return make


def only_row(out) -> dict:
    with open(out / "results.csv") as f:
        (row,) = list(csv.DictReader(f))
    return row


def make_user(cfg_of, name: str, **per_trial):
    return user_factory(cfg_of(f"user={name}"))(**per_trial)


# --- the intervention cost ---------------------------------------------------------------


def test_intervention_cost_is_the_share_of_flagged_steps_where_the_policy_was_right():
    flags = [True, True, True, True, False, False]
    right = [True, False, False, False, True, True]  # unflagged steps do not count
    assert intervention_cost(flags, right) == pytest.approx(0.25)
    assert intervention_cost([True, True], [True, True]) == 1.0


def test_intervention_cost_is_nan_when_nothing_was_projected():
    assert math.isnan(intervention_cost([False, False], [True, False]))
    assert math.isnan(intervention_cost([], []))


def test_intervention_cost_refuses_labels_of_another_length():
    with pytest.raises(IODAError, match="one entry per step"):
        intervention_cost([True, False], [True])


@pytest.mark.parametrize("detector", ["always", "never"])
def test_a_pour_trial_reports_what_its_flags_cost(cfg_of, tmp_path, detector):
    out = tmp_path / detector
    run(cfg_of("condition=ioda", f"detector={detector}", "task.n_beads=0", "task.max_steps=60",
               "task.settle_s=0.05", "episodes=1", "progress=false"), out)
    row = only_row(out)
    cost = float(row["intervention_cost"])
    if detector == "never":  # nothing projected: no cost, not a zero cost
        assert math.isnan(cost)
    else:  # every step projected: the cost is the share of steps the policy got right
        assert cost == pytest.approx(1.0 - float(row["behaviour_fraction"]))
        assert 0.0 < cost < 1.0


# --- the users who set the cup upright between flowers -------------------------------------


def test_the_upright_expectation_user_plans_the_same_pours_with_the_cup_upright_between():
    times = np.array([2.0, 5.0, 8.0])
    held, upright = (ExpectationUser(times, pour_deg=85.0, pour_s=0.6, hold_deg=h)
                     for h in (70.0, 0.0))
    between = np.array([3.5, 6.5])  # halfway between two pour windows
    assert held.planned_roll(between) == pytest.approx(70.0)
    assert upright.planned_roll(between) == pytest.approx(0.0)
    pours = times  # the window centres: both pour at the same angles
    assert upright.planned_roll(pours) == pytest.approx(held.planned_roll(pours))


@pytest.mark.parametrize("name", UPRIGHT_USERS)
def test_the_upright_presets_differ_from_their_user_only_between_flowers(cfg_of, name):
    base = name.removesuffix("_upright")
    a, b = (dict(cfg_of(f"user={n}").user) for n in (base, name))
    changed = {key for key in a.keys() | b.keys() if a.get(key) != b.get(key)} - {"name"}
    assert changed == ({"hold_deg"} if base == "expectation" else {"back_deg"})


def test_the_upright_reactive_user_rolls_back_to_upright_after_each_pour(cfg_of):
    rng = np.random.default_rng(0)
    keys = {"bin_x": (-0.4, -0.2, 0.0, 0.2, 0.4), "bin_half": 0.08, "bead_g": 2.0,
            "tip": 1.0, "rng": rng}
    for name, upright in (("reactive", False), ("reactive_upright", True)):
        user = make_user(cfg_of, name, **keys)
        assert isinstance(user, ReactiveUser)
        for flow_deg in (80.0, 95.0, 110.0):  # wherever the beads last flowed
            user.reset()
            user.flow_deg, user.current = flow_deg, 0
            user._finish(poured=True)
            assert (user.ready_deg == 0.0) is upright, (name, flow_deg)


def test_between_flowers_the_upright_user_keeps_the_cup_within_the_rolls_of_d(cfg_of, tmp_path):
    # The expectation users plan open loop in time, so their rolls need no beads.
    share = {}
    for name in ("expectation", "expectation_upright"):
        out = tmp_path / name
        run(cfg_of("condition=rl", f"user={name}", "task.n_beads=0", "task.max_steps=320",
                   "task.settle_s=0.05", "episodes=1", "progress=false"), out)
        share[name] = 1.0 - float(only_row(out)["tilted_fraction"])
    # Held just short of flowing, the cup is within D's rolls only before the first pour.
    assert share["expectation"] < 0.1
    assert share["expectation_upright"] > share["expectation"] + 0.1


# --- the presets -------------------------------------------------------------------------


def test_the_pour_leaderboard_sweeps_the_paper_users_and_the_upright_one():
    params = compose("config", ["+experiment=leaderboard_pour"],
                     return_hydra_config=True).hydra.sweeper.params
    assert params["user"].split(",") == ["expectation", "reactive", "expectation_upright"]
    assert params["detector"] == "glob(*)"
    levels = params["task.level"].split(",")
    assert "tilt110" not in levels and {"tilt90", "study"} <= set(levels)  # tilt110 repeats study


def test_the_ci_leaderboard_is_the_leaderboard_with_a_smaller_grid():
    full, ci = (compose("config", [f"+experiment={e}"], return_hydra_config=True)
                for e in ("leaderboard_pour", "leaderboard_pour_ci"))
    for key in ("condition", "detector", "metric", "search"):
        assert ci[key] == full[key], key
    assert ci.task.name == "pour" and str(ci.hydra.mode) == "RunMode.MULTIRUN"
    assert ci.episodes < full.episodes and ci.task.n_beads < full.task.n_beads
    full_p, ci_p = full.hydra.sweeper.params, ci.hydra.sweeper.params
    assert ci_p["detector"] == full_p["detector"]
    for key in ("task.level", "user", "task.policy_seed"):
        assert set(ci_p[key].split(",")) < set(full_p[key].split(",")), key


# --- the model ------------------------------------------------------------------------------


def test_the_gantry_nests_the_x_y_z_carriages_around_the_cup():
    world = ET.fromstring(build_xml()).find("worldbody")
    body, chain = world.find("body[@name='carriage_x']"), []
    while body is not None:
        joint = body.find("joint")
        chain.append((body.get("name"), joint.get("name"), joint.get("type"), joint.get("axis")))
        body = body.find("body")
    assert chain == [("carriage_x", "x", "slide", "1 0 0"), ("carriage_y", "y", "slide", "0 1 0"),
                     ("carriage_z", "z", "slide", "0 0 1"), ("cup", "roll", "hinge", "1 0 0")]
