"""The largest stable time step by bisection (issue 11, item 1)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from cortex.stability import max_stable_dt


@functools.lru_cache(maxsize=None)
def explicit_162():
    return max_stable_dt({"mesh": {"n_nodes": 162}, "time": {"integrator": "explicit-euler", "dt": 2e-3}},
                         t_end=0.1, rtol=0.2)


def test_bisection_brackets_the_explicit_limit():
    ds = explicit_162()
    lo, hi = ds.attrs["dt_max"], ds.attrs["dt_unstable"]
    assert ds.attrs["bracketed"] == 1 and hi / lo - 1 <= 0.2
    # the explicit limit at 162 nodes: 4x that of 642 nodes (2.7e-3, MODEL.md §4), h^2 scaling
    assert 6e-3 < lo < hi < 2.5e-2
    stable = ds.outcome.values == "stable"
    assert np.all(ds.dt.values[stable] <= lo) and np.all(ds.dt.values[~stable] >= hi)
    assert set(ds.reason.values[~stable]) == {"grid_mode"}
    assert np.all(ds.failure_time.values[~stable] < 0.1) and np.all(np.isnan(ds.failure_time.values[stable]))
    assert ds.attrs["integrator"] == "explicit-euler" and ds.attrs["n_nodes"] == 162


def test_bdf2_is_stable_far_above_the_explicit_limit():
    limit = explicit_162().attrs["dt_max"]
    ds = max_stable_dt({"mesh": {"n_nodes": 162}, "time": {"integrator": "bdf2", "dt": 4 * limit}},
                       t_end=0.1, max_trials=2)
    assert ds.outcome.values[0] == "stable"


def test_bad_arguments():
    with pytest.raises(ValueError, match="growth"):
        max_stable_dt({}, growth=1.0)
    with pytest.raises(ValueError, match="max_trials"):
        max_stable_dt({}, max_trials=1)
    with pytest.raises(ValueError, match="time.dt"):
        max_stable_dt({"time": {"dt": -1}})
