"""Property tests (Hypothesis): a job written by `write_results` reads back as it was written.

[ioda.core.results.write_results][] then [ioda.core.results.read_job][] must give back
the same rows (every scalar column, value by value), the same summary and config, and
each trial's arrays bit for bit, for any number of trials and any mix of int, float,
bool and text columns (text as the config choices are: names, not numbers).
"""

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ioda.core.results import read_job, summarize, write_results

SETTINGS = settings(max_examples=40, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

names = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True).filter(lambda s: s != "episode")
# Config choices: plugin and variant names (a name pandas would read as a number, a
# boolean or a missing value is not one ioda gives).
choices = st.sampled_from(["knn", "deep_svdd", "l1", "leave_penalty", "return", "far", "kdtree"])
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
KINDS = {
    "int": st.integers(-2**53, 2**53),
    "float": finite,
    "bool": st.booleans(),
    "text": choices,
    "missing": st.one_of(st.none(), finite, st.just(float("nan"))),  # a measure left out
    "message": st.text(max_size=30).map(lambda t: "RuntimeError: " + t),  # an error column
}
arrays = hnp.arrays(dtype=st.sampled_from([np.float64, np.float32, np.int64, np.bool_]),
                    shape=hnp.array_shapes(min_dims=1, max_dims=2, max_side=5))


@st.composite
def jobs(draw):
    """(rows, config): trials with the same columns, some scalars and some arrays."""
    columns = draw(st.dictionaries(names, st.sampled_from(sorted(KINDS)), min_size=1, max_size=5))
    array_keys = draw(st.lists(names.filter(lambda k: k not in columns), max_size=2, unique=True))
    n = draw(st.integers(0, 5))
    rows = []
    for episode in range(n):
        row = {"episode": episode}
        row.update({key: draw(KINDS[kind]) for key, kind in columns.items()})
        row.update({key: draw(arrays) for key in array_keys})
        rows.append(row)
    config = draw(st.dictionaries(names, st.one_of(st.integers(-100, 100), choices, st.booleans()),
                                  max_size=4))
    return rows, config


def same(read, written):
    """A value read from results.csv by pandas equals the one written."""
    if written is None:
        return isinstance(read, float) and math.isnan(read)
    if isinstance(written, bool):
        return bool(read) is written
    if isinstance(written, float):
        return float(read) == written or (math.isnan(written) and math.isnan(float(read)))
    if isinstance(written, int):
        return int(read) == written
    return str(read) == written


@SETTINGS
@given(jobs())
def test_a_written_job_reads_back_whole(job):
    rows, config = job
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "job"
        folder.mkdir()
        summary = write_results(folder, rows, config)
        read = read_job(folder)
        assert read.error is None
        assert read.summary == summary == summarize([{k: v for k, v in r.items()
                                                      if not isinstance(v, np.ndarray)} for r in rows])
        assert read.config == config
        assert len(read.rows) == len(rows)
        for i, row in enumerate(rows):
            for key, value in row.items():
                if isinstance(value, np.ndarray):
                    continue
                got = read.rows[key].iloc[i]
                assert same(got, value), f"row {i} column {key}: wrote {value!r}, read {got!r}"
        trials = read.trial_arrays()
        assert len(trials) == len(rows)
        for row, got in zip(rows, trials, strict=True):
            wanted = {k: v for k, v in row.items() if isinstance(v, np.ndarray)}
            assert set(got) == set(wanted)
            for key, value in wanted.items():
                assert got[key].dtype == value.dtype and got[key].shape == value.shape
                np.testing.assert_array_equal(got[key], value)


def test_a_job_of_no_trials_reads_back(tmp_path):
    """Found by the property above: 0 trials wrote an empty results.csv (no header), which
    read_job could not parse (pandas EmptyDataError)."""
    summary = write_results(tmp_path, [], {"episodes": 0})
    assert summary == {"trials": 0}
    read = read_job(tmp_path)
    assert read.summary == summary and len(read.rows) == 0


def test_a_text_value_with_a_carriage_return_reads_back(tmp_path):
    """Found by the property above: csv.writer with lineterminator='\\n' left a field holding
    '\\r' unquoted, so results.csv read back 2 rows for 1 trial and the complete job was
    declared not whole (resume reran it, the report skipped it)."""
    write_results(tmp_path, [{"episode": 0, "error": "RuntimeError: line\rnext"}], {})
    assert read_job(tmp_path).rows["error"].tolist() == ["RuntimeError: line\rnext"]


def test_a_mean_of_large_finite_values_is_summarized(tmp_path):
    """Found by the property above: the mean of two trials of 9e307 (finite) overflowed to
    inf, and write_results failed with 'Out of range float values are not JSON compliant'."""
    big = 8.98846567431158e307
    summary = write_results(tmp_path, [{"episode": 0, "x": big}, {"episode": 1, "x": big}], {})
    assert summary["x"] == pytest.approx(big)
