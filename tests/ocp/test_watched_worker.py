"""The long-lived watched child: one fork for many calls, killed at the limit, gone after."""

from __future__ import annotations

import gc
import os
import time

import numpy as np
import pytest

from ocpkit.bench import get_problem
from ocpkit.ocp import SOLVERS, DirectCollocation, MultipleShooting
from ocpkit.ocp.solvers.watchdog import SolverHang
from ocpkit.ocp.solvers.watched_worker import WatchedWorker

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_calls_run_in_one_child_and_return_their_values():
    worker = WatchedWorker(lambda x: (x ** 2, os.getpid()))
    a, pid_a = worker(np.arange(4.0), seconds=20)
    b, pid_b = worker(np.arange(300_000.0), seconds=20)  # 2.4 MB each way
    np.testing.assert_array_equal(a, [0.0, 1.0, 4.0, 9.0])
    np.testing.assert_array_equal(b, np.arange(300_000.0) ** 2)
    assert pid_a == pid_b != os.getpid()
    worker.stop()
    assert _gone(pid_a) and not worker.alive


def test_an_error_keeps_the_child_and_is_raised_with_its_message():
    def call(x):
        if x < 0:
            raise RuntimeError("Error in Function::call for 'solver'")
        return os.getpid()

    worker = WatchedWorker(call)
    pid = worker(1, seconds=20)
    with pytest.raises(RuntimeError, match="Error in Function::call for 'solver'"):
        worker(-1, seconds=20)
    assert worker(2, seconds=20) == pid
    worker.stop()


def test_a_spinning_call_is_killed_at_the_limit_and_the_next_call_forks_anew():
    worker = WatchedWorker(lambda s: (time.sleep(s), os.getpid())[1], name="fatrop")
    first = worker(0.0, seconds=20)
    t0 = time.monotonic()
    with pytest.raises(SolverHang, match=r"fatrop did not return within 0\.5 s"):
        worker(60.0, seconds=0.5)
    assert time.monotonic() - t0 < 5.0
    assert _gone(first) and not worker.alive
    second = worker(0.0, seconds=20)
    assert second not in (first, os.getpid())
    worker.stop()


def test_a_child_that_dies_is_a_named_failure():
    worker = WatchedWorker(lambda code: os._exit(code))
    with pytest.raises(SolverHang, match="ended without a result"):
        worker(3, seconds=20)
    assert not worker.alive


def test_a_collected_worker_ends_its_child():
    worker = WatchedWorker(lambda _: os.getpid())
    pid = worker(None, seconds=20)
    del worker
    gc.collect()
    assert _gone(pid)


@pytest.mark.skipif(not SOLVERS["fatrop"].available(), reason="fatrop not in this CasADi")
def test_fatrop_resolves_reuse_one_child_and_give_the_same_result():
    # an exp in a constraint can overflow: this NLP's fatrop solves are watched
    ocp = get_problem("dae-index1").build()
    tr = DirectCollocation(N=20)
    a = ocp.solve(tr, solver="fatrop")
    nlp = ocp.build(tr, "fatrop")
    assert nlp.watchdog_reason() == "exp in a constraint"
    (worker,) = nlp._workers.values()
    pid = worker._pid
    b = ocp.solve(tr, solver="fatrop")
    assert worker._pid == pid and a.success and b.success
    np.testing.assert_array_equal(a.x, b.x)
    assert a.cost == b.cost == pytest.approx(ocp.solve(tr, solver="ipopt").cost, rel=1e-8)
    # a problem where no NaN or inf can appear runs in this process, with no child
    clear, ms = get_problem("bryson-denham").build(), MultipleShooting(N=20)
    assert clear.solve(ms, solver="fatrop").success
    assert clear.build(ms, "fatrop").watchdog_reason() is None
    assert not clear.build(ms, "fatrop")._workers
