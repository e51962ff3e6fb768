"""Workers die with their parent (PR_SET_PDEATHSIG), and a timeout ends the worker's whole
tree, a grandchild that left the process group with ``setsid`` included.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest

from ocpkit._proctree import descendants
from ocpkit.bench.executors import CaseTimeout, run_isolated

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux /proc, prctl")


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[1][0] != "Z"  # a zombie is dead
    except OSError:
        return False


def _wait_dead(pid: int, seconds: float = 5.0) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if not _alive(pid):
            return True
        time.sleep(0.05)
    return False


def spawn_setsid_grandchild_and_hang(pid_file: str) -> None:
    """A case that starts a grandchild in a new session (out of the worker's group)."""
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"],
                            start_new_session=True)
    with open(pid_file, "w") as fh:
        fh.write(str(proc.pid))
    time.sleep(120)


def test_descendants_finds_children_and_grandchildren():
    outer = subprocess.Popen([sys.executable, "-c", textwrap.dedent("""
        import subprocess, sys, time
        p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        print(p.pid, flush=True)
        time.sleep(60)
    """)], stdout=subprocess.PIPE, text=True)
    try:
        grandchild = int(outer.stdout.readline())
        assert descendants(outer.pid) == [grandchild]
        assert os.getpid() not in descendants(outer.pid)
    finally:
        outer.kill()
        outer.wait()
        os.kill(grandchild, 9)


def test_a_timeout_kills_a_setsid_grandchild_too(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    with pytest.raises(CaseTimeout):
        run_isolated(spawn_setsid_grandchild_and_hang, (str(pid_file),), timeout=6.0)
    grandchild = int(pid_file.read_text())
    assert _wait_dead(grandchild), "the setsid grandchild survived the timeout"


def test_a_worker_dies_with_its_parent_even_when_the_parent_is_killed(tmp_path):
    # the parent starts a worker that sets PR_SET_PDEATHSIG, then is SIGKILLed: no chance
    # to clean up; the kernel kills the worker
    parent = subprocess.Popen([sys.executable, "-c", textwrap.dedent("""
        import os, subprocess, sys
        code = ("import os, time\\n"
                "from ocpkit._proctree import die_with_parent\\n"
                f"die_with_parent({os.getpid()})\\n"
                "print(os.getpid(), flush=True)\\n"
                "time.sleep(120)\\n")
        child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        print(child.stdout.readline().strip(), flush=True)
        import time; time.sleep(120)
    """)], stdout=subprocess.PIPE, text=True, env={**os.environ})
    worker = int(parent.stdout.readline())
    assert _alive(worker)
    parent.kill()
    parent.wait()
    assert _wait_dead(worker), "the worker outlived its killed parent"
