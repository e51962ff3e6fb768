"""A worker's process tree on Linux: die with the parent, and end the whole tree.

- `die_with_parent`: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` through ctypes, so the kernel
  kills the worker when the process that started it dies, even while the worker is stuck
  in C code that holds the GIL (where a watching thread never runs).
- `adopt_orphans`: ``prctl(PR_SET_CHILD_SUBREAPER)``: a grandchild whose parent exits (or
  that called ``setsid`` to leave the worker's process group) is re-parented to the worker
  instead of init, so it stays in the worker's tree.
- `kill_tree`: SIGKILL a process and every descendant found through ``/proc`` (their parent
  links), which reaches the ``setsid`` descendants a process-group kill misses.

Elsewhere (not Linux) the first two do nothing and `kill_tree` kills the process only.
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["die_with_parent", "adopt_orphans", "descendants", "kill_tree"]

_PR_SET_PDEATHSIG = 1
_PR_SET_CHILD_SUBREAPER = 36


def _prctl(option: int, value: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(option, value, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def die_with_parent(parent: int | None = None) -> bool:
    """Have the kernel SIGKILL this process when its parent dies; True if set. With
    `parent` (the pid it should have), exit at once if that parent is already gone.
    """
    ok = _prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))
    if ok and parent is not None and os.getppid() != parent:
        os._exit(1)  # the parent died before the setting took: nobody waits for us
    return ok


def adopt_orphans() -> bool:
    """Make this process the reaper of its orphaned descendants; True if set."""
    return _prctl(_PR_SET_CHILD_SUBREAPER, 1)


def descendants(pid: int) -> list[int]:
    """Every live descendant of `pid` (children first), from the parent links in ``/proc``."""
    parents: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as fh:
                stat = fh.read()
        except OSError:
            continue
        # "pid (comm) state ppid ...": comm may hold spaces and parentheses
        fields = stat[stat.rfind(b")") + 2:].split()
        if len(fields) > 1:
            parents.setdefault(int(fields[1]), []).append(int(entry))
    out: list[int] = []
    todo = [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            if child not in out:
                out.append(child)
                todo.append(child)
    return out


def kill_tree(pid: int) -> None:
    """SIGKILL `pid`'s descendants and its process group (a group led by `pid`), then
    `pid`: the worker is stopped first, so that it starts no new process meanwhile.
    """
    try:
        os.kill(pid, signal.SIGSTOP)
    except (ProcessLookupError, PermissionError):
        pass
    for child in descendants(pid):
        try:
            os.kill(child, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            continue
    for kill in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
        try:
            kill()
        except (ProcessLookupError, PermissionError):
            continue
