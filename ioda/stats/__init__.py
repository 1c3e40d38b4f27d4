"""Statistics that tasks and reports share, one floor above the core.

The paper's tests ([ioda.stats.ttest][]: Student's t-test and the JZS Bayes factor),
confidence intervals ([ioda.stats.intervals][]), Pearson's correlation
([ioda.stats.pearson][]), the aggregates of Agarwal et al. (2021) over runs and tasks
([ioda.stats.aggregate][], [ioda.stats.rescale][], [ioda.stats.improvement][],
[ioda.stats.paired][]) and the one
way a "mean ± CI" is written ([ioda.stats.format][]). It imports only `ioda.core`, numpy and
scipy.
"""

from ioda.stats.aggregate import (
    iqm,
    performance_profile,
    stratified_bootstrap_ci,
    task_mean,
    task_mean_ci,
)
from ioda.stats.format import format_mean_ci, format_value
from ioda.stats.improvement import probability_of_improvement, probability_of_improvement_ci
from ioda.stats.intervals import mean_ci, nested_mean_ci
from ioda.stats.paired import paired_difference_ci
from ioda.stats.pearson import correlation
from ioda.stats.rescale import normalise, task_ranges
from ioda.stats.ttest import (
    CAUCHY_SCALE,
    SMALL_GROUP,
    TOO_SMALL_NOTE,
    Comparison,
    compare,
    jzs_bayes_factor,
    jzs_log_bayes_factor,
)

__all__ = [
    "CAUCHY_SCALE",
    "SMALL_GROUP",
    "TOO_SMALL_NOTE",
    "Comparison",
    "compare",
    "correlation",
    "format_mean_ci",
    "format_value",
    "iqm",
    "jzs_bayes_factor",
    "jzs_log_bayes_factor",
    "mean_ci",
    "nested_mean_ci",
    "normalise",
    "paired_difference_ci",
    "performance_profile",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "stratified_bootstrap_ci",
    "task_mean",
    "task_mean_ci",
    "task_ranges",
]
