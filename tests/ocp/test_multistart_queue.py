"""Local queue workers of the multi-start search: work stealing, a worker that dies before
its first start, no process left behind (results on 1 and 2 workers: test_multistart.py).
"""

import importlib
import inspect
import os
import time

import pytest

from ocpkit._proctree import descendants
from ocpkit.ocp import OCP, multistart
from ocpkit.ocp.multistart import make_starts
from tests.ocp.test_multistart import TR, SlowInWorker, double_well

queue = importlib.import_module("ocpkit.ocp.multistart.queue")
run = importlib.import_module("ocpkit.ocp.multistart.run")
DEFAULT_SOLVER = inspect.signature(OCP.solve).parameters["solver"].default


class ExitOnLoad:
    """Kills the process that unpickles it: a worker that dies before its first start."""

    def __reduce__(self):
        return (os._exit, (9,))


def test_a_slow_start_holds_one_worker_while_the_other_takes_the_rest(processes_before):
    ocp = double_well()
    starts = make_starts(ocp, ocp.build(TR), 8, 0, 0.25, {"x": SlowInWorker(1.0)})
    problem = run.pack((ocp.unbuilt_copy(), TR, DEFAULT_SOLVER, None))
    with queue.WorkQueue(problem, 2, None) as q:
        deadline = time.monotonic() + 60
        while not all(queue._ready_path(q.folder, k).exists() for k in (0, 1)):
            assert time.monotonic() < deadline, "the workers did not build within 60 s"
            time.sleep(0.01)  # both built and waiting: the one not on start 0 takes the rest
        q.publish([(s.index, s.guess) for s in starts])
        outcomes = q.wait()
    assert sorted(outcomes) == list(range(8)) and all(o.kind == "ok" for o in outcomes.values())
    slow = outcomes[0].slot
    # round-robin batches would give each worker 4 starts; the queue gives the slow one 1
    assert [i for i, o in outcomes.items() if o.slot == slow] == [0]
    assert outcomes[0].seconds >= 1.0 > max(o.seconds for i, o in outcomes.items() if i)
    assert not set(descendants(os.getpid())) - processes_before


def test_a_worker_that_dies_before_its_first_start_fails_its_starts_without_losing_them(
        processes_before):
    ocp = double_well()
    ocp.worker_bomb = ExitOnLoad()  # pickled with the OCP: the workers die unpickling it
    t0 = time.perf_counter()
    ms = multistart(ocp, TR, 5, seed=0, workers=2, progress=False)
    assert time.perf_counter() - t0 < 30
    assert ms.best is None and ms.solutions == [None] * 5 and not ms.optima
    assert [(f.start, f.kind) for f in ms.failures] == [(i, "crashed") for i in range(5)]
    for f in ms.failures:
        assert "worker failed before its first start" in f.reason and "exit code 9" in f.reason
    assert "5 failed" in ms.table() and "5 crashed" in ms.table()
    assert not set(descendants(os.getpid())) - processes_before


@pytest.mark.parametrize("workers", [1, 2])
def test_close_before_publishing_ends_the_workers(workers, processes_before):
    """An error while the starts are made (a bad guess) leaves no worker behind."""
    problem = run.pack((double_well().unbuilt_copy(), TR, DEFAULT_SOLVER, None))
    with pytest.raises(RuntimeError, match="made up"):
        with queue.WorkQueue(problem, workers, 60.0):
            time.sleep(0.1)  # the workers are starting
            raise RuntimeError("made up")
    assert not set(descendants(os.getpid())) - processes_before


def test_workers_use_cached_libraries_but_start_no_compile(monkeypatch):
    from ocpkit._casadi import background

    monkeypatch.delenv(background.JIT_ENV, raising=False)
    assert background.compiles_allowed()
    run.worker_jit()  # what a worker process does first
    assert os.environ[background.JIT_ENV] == background.JIT_CACHED
    assert background.auto_enabled() and not background.compiles_allowed()
    monkeypatch.setenv(background.JIT_ENV, "off")  # a user's "off" stays off
    run.worker_jit()
    assert os.environ[background.JIT_ENV] == "off" and not background.auto_enabled()
