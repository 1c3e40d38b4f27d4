"""The input checks' messages, word for word: each names the input, the bad value and what is accepted.

A user reads only the message; a check whose message lost the value or the accepted
range (mutation testing's "wording" survivors) still refuses, but no longer says why.
"""

import re

import numpy as np
import pytest
import scipy.sparse

from ioda.core.errors import IODAError, NotFittedError
from ioda.core.validation import (
    as_states,
    check_bool,
    check_fitted,
    check_fitted_finite,
    check_float,
    check_int,
    check_ints,
    check_seed,
    check_str,
)


def refused(call, message):
    """`call()` raises an IODAError whose whole message is `message`."""
    with pytest.raises(IODAError, match=f"^{re.escape(message)}$"):
        call()


@pytest.mark.parametrize("X, kwargs, message", [
    (scipy.sparse.csr_matrix(np.eye(2)), {}, "states must be a dense array: sparse input is not "
     "supported, got csr_matrix"),
    (np.ones((2, 2), dtype=bool), {"name": "history"}, "history must be numbers, got booleans "
     "(dtype bool); convert them explicitly (e.g. X.astype(float)) if 0/1 is what you mean"),
    (np.array([["a"]]), {}, "states must be numeric, got dtype <U1"),
    (np.zeros((2, 2, 2)), {"name": "X"}, "X must have shape (n, d) or (d,), got shape (2, 2, 2)"),
    (np.zeros((3, 0)), {}, "got states of 0 feature(s) (shape=(3, 0)) while a minimum of 1 is "
     "required."),
    (np.zeros((2, 3)), {"dim": 4, "name": "queries"}, "queries have dimension 3, expected 4 (the "
     "dimension seen at fit)"),
    (np.zeros((1, 3)), {"min_rows": 2, "name": "history"}, "history must hold at least 2 row(s), got 1"),
    (np.array([[0.0, 1.0], [2.0, np.inf]]), {}, "states must be finite; row 1 column 1 is inf "
     "(NaN and inf are refused)"),
])
def test_as_states_names_the_input_and_its_problem(X, kwargs, message):
    refused(lambda: as_states(X, **kwargs), message)


def test_the_parameter_checks_name_the_owner_the_value_and_the_range():
    refused(lambda: check_int("k", 0, low=1, owner="knn"), "knn: k must be an integer >= 1, got 0 (int)")
    refused(lambda: check_int("k", 9, low=1, high=8), "k must be an integer in [1, 8], got 9 (int)")
    refused(lambda: check_int("k", 2.0, high=8), "k must be an integer <= 8, got 2.0 (float)")
    refused(lambda: check_int("k", True), "k must be an integer, got True (bool)")
    refused(lambda: check_float("q", 1.0, low=0, high=1, low_open=True, high_open=True),
            "q must be a finite number in (0, 1), got 1.0 (float)")
    refused(lambda: check_float("q", 0, low=0, low_open=True), "q must be a finite number > 0, got 0 (int)")
    refused(lambda: check_float("q", -1, low=0), "q must be a finite number >= 0, got -1 (int)")
    refused(lambda: check_float("q", 2, high=1, high_open=True), "q must be a finite number < 1, got 2 (int)")
    refused(lambda: check_float("q", float("nan")), "q must be a finite number, got nan (float)")
    refused(lambda: check_bool("progress", 1, owner="learned"),
            "learned: progress must be True or False, got 1 (int)")
    refused(lambda: check_str("inner", "", owner="window"),
            "window: inner must be a non-empty string, got '' (str)")
    refused(lambda: check_str("aggregate", "sum", choices=("max", "mean")),
            "aggregate must be one of ['max', 'mean'], got 'sum' (str)")
    refused(lambda: check_ints("axes", [0, 0], low=0, high=2, min_len=1, distinct=True),
            "axes must be a list of at least 1 distinct integers in [0, 2], got [0, 0]")
    refused(lambda: check_ints("axes", "01", low=0), "axes must be a list of integers >= 0, got '01'")
    refused(lambda: check_ints("axes", [3], high=2), "axes must be a list of integers <= 2, got [3]")
    refused(lambda: check_seed(-1, owner="iforest"),
            "iforest: seed must be an integer in [0, 4294967295], got -1 (int)")
    refused(lambda: check_seed(2**32, name="rng"), "rng must be an integer in [0, 4294967295], "
            "got 4294967296 (int)")


def test_the_fitted_checks_name_the_quantity_and_the_cause():
    refused(lambda: check_fitted_finite("the threshold", np.nan, owner="knn", cause="rescale"),
            "knn: the threshold fitted on the history is nan; it must be finite: rescale")
    refused(lambda: check_fitted_finite("the scale", np.array([1.0, 0.0]), positive=True),
            "the scale fitted on the history is [1. 0.]; it must be finite and > 0")
    refused(lambda: check_fitted_finite("w", np.r_[np.ones(6), np.inf, np.nan]),
            "w fitted on the history is 2 of 8 entries bad, e.g. [inf nan]; it must be finite")

    class Thing:
        pass

    with pytest.raises(NotFittedError,
                       match=r"^Thing is not fitted yet \(no dim_\); call fit before using it$"):
        check_fitted(Thing(), "dim_")
    with pytest.raises(NotFittedError, match=r"^Thing is not fitted yet; call fit before using it$"):
        check_fitted(Thing())


# -- a Minari dataset's metadata, read by ioda before Minari ---------------------------------


def test_the_minari_metadata_checks_name_the_file_and_the_problem(tmp_path):
    from ioda.core import minari_io
    from ioda.core.minari_io import check_metadata

    data = tmp_path / "ds" / "data"
    data.mkdir(parents=True)
    path = data / "metadata.json"
    with pytest.raises(IODAError, match=f"^cannot read the Minari metadata {re.escape(repr(str(path)))}: "):
        check_metadata(data)
    path.write_text("[1, 2]")
    refused(lambda: check_metadata(data),
            f"the Minari metadata {str(path)!r} must be a JSON object, got list")
    path.write_text("{not json")
    with pytest.raises(IODAError, match=f"^the Minari metadata {re.escape(repr(str(path)))} is not JSON: "):
        check_metadata(data)
    path.write_text('{"observation_space": "{}", "env_spec": "evil:call"}')
    with pytest.raises(IODAError, match=(
            f"^the Minari dataset at {re.escape(repr(str(tmp_path / 'ds')))} does not record its "
            r"action_space in data/metadata.json; Minari would make its environment from env_spec "
            r"\('evil:call'\) to get them, which imports and runs the spec's entry point\. Refused: ")):
        check_metadata(data)
    path.write_text('{"env_spec": null}')
    with pytest.raises(IODAError, match=r"does not record its observation_space and action_space in "):
        check_metadata(data)
    head = '{"observation_space": "{}", "action_space": "{}", "pad": "'
    limit = minari_io.METADATA_LIMIT
    path.write_text(head + "x" * (limit - len(head) - 2) + '"}')  # exactly the limit: read
    assert path.stat().st_size == limit and check_metadata(data)["action_space"] == "{}"
    path.write_text(head + "x" * (limit - len(head) - 1) + '"}')  # one byte over
    refused(lambda: check_metadata(data),
            f"the Minari metadata {str(path)!r} is over {16 * 2**20} bytes; refused")
