"""Test kits for the contracts, for our tests and a third party's, like scikit-learn's and Gymnasium's.

One module per contract, one function per rule: [ioda.testing.detectors][],
[ioda.testing.metrics][], [ioda.testing.searches][] and [ioda.testing.tasks][] hold the
``check_<rule>`` functions, each runnable on its own; [ioda.testing.estimators][] holds
the applicable subset of scikit-learn's estimator checks. A plugin's check takes a plugin
class (built with its `test_params`), an unfitted instance, or the module's case (a
[PluginCase][ioda.testing.common.PluginCase], which shares one fitted plugin between
checks), with the case's options, and raises `AssertionError` naming the broken rule;
`check_name` and `check_clone` are the same for every kind. A third-party package tests
its plugins and tasks with them:

```python
from ioda.testing import check_task, parametrize_with_checks

@parametrize_with_checks([MyDetector, MyMetric(p=3)])
def test_my_plugins(check):
    check()

def test_my_task():
    check_task(MyTask, overrides={"max_steps": 30})
```

which reports, for instance, `test_my_plugins[MyDetector-check_far_states_flagged]`.
[check_detector][ioda.testing.parametrize.check_detector],
[check_metric][ioda.testing.parametrize.check_metric],
[check_search][ioda.testing.parametrize.check_search] and
[check_task][ioda.testing.parametrize.check_task] run all of one's checks at once.

A plugin given as a class is built with its declared `test_params` (fast settings,
fewer epochs say); a plugin given as an instance is checked with its own parameters.
The checks call only the public contract (`fit`, `score`, `predict`, `embed`,
`pairwise`, `distance`, `query`, and the declared abilities), so a plugin that
overrides public methods directly passes them as well as one built on the template.
"""

from ioda.testing.detectors import detector_checks
from ioda.testing.estimators import sklearn_checks
from ioda.testing.metrics import metric_checks
from ioda.testing.parametrize import (
    check_detector,
    check_metric,
    check_search,
    check_task,
    parametrize_with_checks,
    plugin_checks,
)
from ioda.testing.searches import search_checks
from ioda.testing.tasks import task_checks

__all__ = [
    "check_detector",
    "check_metric",
    "check_search",
    "check_task",
    "detector_checks",
    "metric_checks",
    "parametrize_with_checks",
    "plugin_checks",
    "search_checks",
    "sklearn_checks",
    "task_checks",
]
