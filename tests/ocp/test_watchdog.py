"""The watchdog of solver calls: a forked call returns its value, its error, or is killed."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from ocpkit.ocp.solvers.watchdog import SolverHang, guarded_call, needs_watchdog, watchdog_limit

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")


def test_a_call_that_returns_gives_its_value_computed_in_the_child():
    parent = os.getpid()
    outs, pid = guarded_call(lambda: ({"x": np.arange(5.0) ** 2}, os.getpid()), seconds=20)
    np.testing.assert_array_equal(outs["x"], [0.0, 1.0, 4.0, 9.0, 16.0])
    assert pid != parent


def test_a_large_result_crosses_the_pipe_whole():
    big = np.random.default_rng(3).standard_normal(300_000)  # 2.4 MB: many pipe reads
    out = guarded_call(lambda: big * 2.0, seconds=20)
    np.testing.assert_array_equal(out, big * 2.0)


def test_an_error_in_the_child_is_raised_with_its_message():
    def boom():
        raise RuntimeError("Error in Function::call for 'solver'")
    with pytest.raises(RuntimeError, match="Error in Function::call for 'solver'"):
        guarded_call(boom, seconds=20)


def test_a_spinning_call_is_killed_at_the_limit_and_named():
    t0 = time.monotonic()
    with pytest.raises(SolverHang, match=r"fatrop did not return within 0\.5 s"):
        guarded_call(lambda: time.sleep(60), seconds=0.5, name="fatrop")
    assert time.monotonic() - t0 < 5.0


def test_a_child_that_dies_is_a_named_failure():
    with pytest.raises(SolverHang, match="ended without a result"):
        guarded_call(lambda: os._exit(3), seconds=20)


def test_only_fatrop_runs_under_the_watchdog():
    assert needs_watchdog("fatrop")
    assert not needs_watchdog("ipopt") and not needs_watchdog("sqpmethod")
    assert not needs_watchdog(None)


def test_the_limit_grows_with_the_nlp():
    assert watchdog_limit(0) == 8.0
    assert watchdog_limit(50) == pytest.approx(8.05)
    assert watchdog_limit(16_000) == pytest.approx(24.0)  # P1 at N = 3200: solves in ~0.5 s
