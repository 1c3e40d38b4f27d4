"""The reacher meets ioda's task contract, checked by ioda's own test kit, one test per rule.

`ioda.testing.check_task` sets the task up from its config folder, runs its gymnasium env
through gymnasium's env checker, runs one trial twice and checks the results: what
ioda-bench and ioda-report rely on. Each rule is a test of its own, e.g.
`test_reacher_meets_the_task_contract[Reacher-check_results_deterministic]`.
"""

from ioda.testing import parametrize_with_checks

from ioda_reacher.task import Reacher


@parametrize_with_checks([Reacher], overrides={"history_rollouts": 40})
def test_reacher_meets_the_task_contract(check):
    check()
