"""`ocpkit._forked.fork_child`: a call in a fork of the test process, with the same outcomes
as `run_isolated` (a value, the child's exception, a crash with its output, a timeout), in its
own process group, leaving no process behind.
"""

from __future__ import annotations

import os
import sys
import time

import pytest

from ocpkit._forked import fork_child
from ocpkit._parallel import CaseTimeout, WorkerCrashed, WorkerError
from ocpkit._proctree import descendants

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")


def _pid_and_group(x: int) -> tuple[int, int, int]:
    return x * 2, os.getpid(), os.getpgid(0)


def _raise() -> None:
    raise ValueError("made up in the child")


def _crash() -> None:
    os.write(1, b"last words\n")  # fd 1 (pytest replaces sys.stdout in this process)
    os._exit(3)


def test_a_value_comes_back_from_a_child_in_its_own_group(processes_before):
    child = fork_child(_pid_and_group, (21,))
    value, pid, group = child.result(timeout=30)
    assert value == 42 and pid == child.pid != os.getpid() and group == child.pid
    assert "numpy" in sys.modules  # what the parent imported (no fresh interpreter)
    assert not set(descendants(os.getpid())) - processes_before


def test_the_childs_exception_and_a_crash_are_named(processes_before):
    with pytest.raises(WorkerError, match="ValueError: made up in the child"):
        fork_child(_raise).result(timeout=30)
    with pytest.raises(WorkerCrashed, match=r"exit code 3\); last output: last words"):
        fork_child(_crash).result(timeout=30)
    assert not set(descendants(os.getpid())) - processes_before


def test_a_child_past_its_time_limit_is_killed(processes_before):
    t0 = time.perf_counter()
    with pytest.raises(CaseTimeout, match="time limit of 0.5 s exceeded"):
        fork_child(time.sleep, (60,)).result(timeout=0.5)
    assert time.perf_counter() - t0 < 10
    assert not set(descendants(os.getpid())) - processes_before
