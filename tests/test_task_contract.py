"""``ioda.testing.check_task``: the built-in tasks meet the task contract, and each rule catches its break.

The line task (``ioda_public_plugins.line``, next to this file) is written as a third
party would write one; each test below breaks one rule of it and expects the check of
that rule, by name, to say what is wrong.
"""

from dataclasses import replace

import numpy as np
import pytest
from ioda_public_plugins.line import Line, LineEnv

import ioda
from ioda.testing import check_task, parametrize_with_checks, task_checks
from ioda.testing.tasks import check_oracle_alignment

FAST_POUR = {"max_steps": 30, "n_beads": 20}
POUR_TIMING = ("trial_cpu_s", "trial_wall_s")  # CPU and wall seconds of the trial


@parametrize_with_checks([ioda.get_plugin("task", "nav2d")], overrides={"max_steps": 60})
def test_nav2d_meets_the_task_contract(check):
    check()


@parametrize_with_checks([ioda.get_plugin("task", "pour")], overrides=FAST_POUR, volatile=POUR_TIMING)
def test_pour_meets_the_task_contract(check):
    check()


def test_a_complete_third_party_task_passes_and_each_check_has_its_id():
    check_task(Line)
    names = [name for name, _ in task_checks(Line)]
    assert names[0] == "check_class_attributes" and "check_env_passes_gymnasium_checker" in names
    assert "check_oracle_alignment" in names and len(names) == len(set(names))


def test_each_check_runs_on_its_own():
    check_oracle_alignment(Line, overrides={"max_steps": 20})


def fails(task, check: str, message: str, **options) -> None:
    with pytest.raises(AssertionError, match=f"^{check}: .*{message}"):
        check_task(task, **options)


def test_a_missing_attribute_is_the_only_check_a_task_gets():
    no_user = type("NoUser", (ioda.Task,), {k: v for k, v in vars(Line).items()
                                             if k not in ("default_user", "__dict__", "__weakref__")})
    assert [name for name, _ in task_checks(no_user)] == ["check_class_attributes"]
    fails(no_user, "check_class_attributes", "missing class attribute\\(s\\) default_user")


def test_an_oracle_of_the_next_observation_is_caught():
    class NextObservation(Line):
        def results(self, setup, trial, episode):  # labels observations[t + 1]: one step late
            return {**super().results(setup, trial, episode),
                    "oracle_outside": np.abs(episode.observations[1:]).max(axis=1) > 1.0}

    fails(NextObservation, "check_oracle_alignment", "changed with the observation after the last step")


def test_an_oracle_of_every_observation_is_caught():
    class EveryObservation(Line):
        def results(self, setup, trial, episode):
            return {**super().results(setup, trial, episode),
                    "oracle_outside": np.abs(episode.observations).max(axis=1) > 1.0}

    fails(EveryObservation, "check_oracle_alignment", "must be a \\(\\d+,\\) bool array, one label per step")


def test_a_main_metric_the_results_lack_is_caught():
    class Renamed(Line):
        main_metric = "distance"

    fails(Renamed, "check_result_columns", "main_metric 'distance' is not a scalar column")


def test_a_declared_column_the_results_lack_is_caught():
    class Promises(Line):
        columns = {**Line.columns, "bin_*_g": "beads per bin"}

    fails(Promises, "check_declared_columns", "columns declares \\['bin_\\*_g'\\]")


def test_results_that_are_not_seeded_are_caught():
    class Unseeded(Line):
        def results(self, setup, trial, episode):
            noise = float(np.random.default_rng().normal())
            return {**super().results(setup, trial, episode), "noise": noise}

    fails(Unseeded, "check_results_deterministic", "\\['noise'\\] differ between two runs")
    check_task(Unseeded, volatile=("noise",))  # a column declared volatile is not compared


def test_a_partition_wider_than_the_action_space_is_caught():
    class Wide(Line):
        def setup(self, cfg):
            return replace(super().setup(cfg), partition=ioda.Partition([0], 3))

    fails(Wide, "check_setup", "the policy must map an observation to 3 finite action values")


def test_an_env_that_ignores_the_reset_seed_is_caught_by_gymnasiums_checker():
    class Unseeded(LineEnv):
        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.pos = np.random.default_rng().uniform(-1.0, 1.0, size=2)
            return self.pos.copy(), {}

    class UnseededLine(Line):
        def setup(self, cfg):
            return replace(super().setup(cfg), env=Unseeded())

    fails(UnseededLine, "check_env_passes_gymnasium_checker", "gymnasium's env checker")


def test_overrides_are_typed_and_checked_as_ioda_bench_checks_them():
    check_task(Line, overrides={"max_steps": 5, "gain_hint": 2})
    with pytest.raises(ioda.IODAError, match="task 'line' has no key\\(s\\) 'max_stepz'"):
        check_task(Line, overrides={"max_stepz": 5})
