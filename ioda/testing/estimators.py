"""The applicable subset of scikit-learn's own estimator checks, as named checks.

Every ioda plugin is a scikit-learn estimator (`get_params`, `set_params`, `clone`);
[sklearn_checks][ioda.testing.estimators.sklearn_checks] says which of scikit-learn's
checks apply to which kind of plugin, and why the others do not.
"""

from __future__ import annotations

from collections.abc import Iterator

from ioda.core.base import Detector, Metric, Search
from ioda.testing.common import Check, named, prototype

KINDS = (Detector, Metric, Search)


def base_of(plugin) -> type:
    """The contract (`Detector`, `Metric` or `Search`) a plugin class or instance implements."""
    cls = plugin if isinstance(plugin, type) else type(plugin)
    for base in KINDS:
        if isinstance(cls, type) and issubclass(cls, base):
            return base
    raise TypeError(f"{plugin!r} is not an ioda Detector, Metric or Search")


# Applicable to every plugin: construction and parameters.
_SKLEARN_PARAMS_CHECKS = (
    "check_no_attributes_set_in_init",
    "check_parameters_default_constructible",
    "check_get_params_invariance",
    "check_set_params",
    "check_estimator_cloneable",
    "check_estimator_repr",
    "check_do_not_raise_errors_in_init_or_set_params",
)
# Applicable where `fit(X, y=None)` is the signature (detectors, metrics).
_SKLEARN_FIT_CHECKS = (
    "check_estimators_fit_returns_self",
    "check_estimators_overwrite_params",
    "check_dont_overwrite_parameters",
    "check_fit_check_is_fitted",
    "check_estimators_unfitted",
    "check_estimators_nan_inf",
    "check_estimators_empty_data_messages",
    "check_estimators_dtypes",
    "check_estimator_sparse_tag",
    "check_estimator_sparse_array",
    "check_estimator_sparse_matrix",
    "check_fit2d_1feature",
    "check_estimators_pickle",
    "check_readonly_memmap_input",
    "check_f_contiguous_array_estimator",
)
# Applicable to detectors, whose `predict` and `decision_function` score states.
_SKLEARN_DETECTOR_CHECKS = (
    "check_fit_idempotent",
    "check_dict_unchanged",
    "check_methods_subset_invariance",
    "check_methods_sample_order_invariance",
)


def sklearn_checks(plugin, *, params: dict | None = None) -> Iterator[Check]:
    """The applicable subset of scikit-learn's estimator checks, as named checks.

    Every plugin gets the checks of construction and parameters (`__init__` only
    stores its arguments, `get_params`/`set_params`/`clone`/`repr` work). Detectors
    and metrics, whose `fit(X, y=None)` follows scikit-learn's signature, also get the
    checks that fitting returns `self`, sets only `_`-suffixed attributes and leaves
    parameters alone, refuses NaN/inf, empty and sparse input, handles dtypes,
    read-only and Fortran-ordered arrays, and pickles. Detectors get the checks that
    `predict`/`decision_function` do not depend on how states are batched or ordered,
    do not change the detector, and give the same result after a second `fit`.

    Left out, because they test a convention ioda's contract replaces:

    - `check_fit_score_takes_y`, `check_pipeline_consistency`: scikit-learn's
      `score(X, y)` is a goodness of fit; a detector's `score(X)` is each state's
      unfamiliarity.
    - `check_fit2d_predict1d`, `check_fit1d`: ioda takes a `(d,)` array as one state.
    - `check_n_features_in`, `check_n_features_in_after_fitting`: ioda records the
      state dimension as `dim_`.
    - `check_dtype_object`: ioda refuses object arrays rather than coercing them.
    - `check_complex_data`, `check_fit2d_1sample`: they match scikit-learn's wording
      of an error ioda raises in its own words.
    - `check_array_api_input` and the classifier, regressor, transformer, clusterer
      and outlier-detector checks: other estimator types (scikit-learn's outlier
      detectors predict -1/+1; ioda's predict True for out of distribution).

    Searches, whose `fit(states, metric)` takes a metric where scikit-learn passes `y`,
    get only the checks of construction and parameters.

    Args:
        plugin: a plugin class (built with its `test_params`) or unfitted instance.
        params: constructor arguments that override those.

    Yields:
        `(name, check)` pairs; `check()` raises `AssertionError` naming the broken rule.
    """
    from sklearn.utils import estimator_checks

    base = base_of(plugin)
    proto = prototype(plugin, base, params)
    names = _SKLEARN_PARAMS_CHECKS
    if base is not Search:
        names += _SKLEARN_FIT_CHECKS
    if base is Detector:
        names += _SKLEARN_DETECTOR_CHECKS
    label = type(proto).__name__
    for name in names:
        sk_check = getattr(estimator_checks, name)
        yield name, named(sk_check, label, proto)[1]
