"""Problems and runners for the bench tests that misbehave on purpose.

They live in a plain module (not a test file) so worker processes import them cheaply;
tests/bench is on ``sys.path`` under pytest, and workers inherit the parent's path.
"""

from __future__ import annotations

import os
import time

from ocpkit.bench import Problem
from ocpkit.dynamics import Model


def _exit_ode(x, u, p):
    # The ode is evaluated when the Model is built (inside Problem.build, in the worker).
    os._exit(13)


def build_crashing():
    from ocpkit.ocp import OCP

    model = Model(states=["pos"], controls=["u"], ode=_exit_ode, name="crasher")
    return OCP(model, horizon=1.0)


def build_hanging():
    time.sleep(600)


CRASHING = Problem("crashing", "its model calls os._exit while being built", build_crashing)
HANGING = Problem("hanging", "its build sleeps past any time limit", build_hanging)


def slow_runner(case):
    """`run_case`, then a pause: gives a kill test time to strike between cases."""
    from ocpkit.bench import run_case

    record = run_case(case)
    time.sleep(0.4)
    return record


def quick_runner(case):
    """A record for `case` without solving anything, after a pause (for lock tests)."""
    from ocpkit.bench.worker import failure_record

    time.sleep(0.15)
    record = failure_record(case, "error", "quick_runner: no solve")
    record["runner_pid"] = os.getpid()
    return record


def spawn_and_hang(pid_file):
    """Start a grandchild that sleeps, write its pid, then hang past any time limit."""
    import subprocess

    child = subprocess.Popen(["sleep", "120"])
    with open(pid_file, "w") as fh:
        fh.write(str(child.pid))
    time.sleep(600)
