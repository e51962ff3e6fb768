"""A call in a fork of this process: `run_isolated`'s child without a fresh interpreter.

`fork_child` starts ``fn(*args)`` in a fork (POSIX only), with the same child entry point,
process group, parent-death handling, output log and outcomes (a value, `WorkerError`,
`WorkerCrashed`, `CaseTimeout`) as `ocpkit._parallel.run_isolated`; local multi-start workers
use it to skip an interpreter's start-up and imports.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ._parallel import (
    CaseTimeout,
    WorkerCrashed,
    WorkerError,
    _exit_reason,
    _kill_group,
    _run_child,
    _tail,
)

__all__ = ["ForkedChild", "fork_child"]


class _Forked:
    """A forked child as much of `subprocess.Popen` as `_kill_group` and `run_forked` use."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                done, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # reaped elsewhere: its exit status is lost
                self.returncode = 255
                return self.returncode
            if done:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() > end:
                raise subprocess.TimeoutExpired("fork", timeout or 0.0)
            time.sleep(0.005)
        assert self.returncode is not None
        return self.returncode


class ForkedChild:
    """A call running in a fork of this process (`fork_child`); `result` waits for it."""

    def __init__(self, fn: Callable[..., Any], args: Sequence[Any]) -> None:
        parent = os.getpid()
        self._tmp = tempfile.TemporaryDirectory(prefix="ocpkit-case-")
        self.result_path = Path(self._tmp.name) / "result.pickle"
        self.log_path = Path(self._tmp.name) / "output.log"
        log = os.open(self.log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        try:
            pid = os.fork()
            if pid == 0:  # the child: never returns into the caller's code
                code = 70
                try:
                    os.setsid()  # its own process group: a kill takes its children
                    os.dup2(log, 1)
                    os.dup2(log, 2)
                    code = _run_child(parent, fn, args, str(self.result_path))
                finally:
                    os._exit(code)
        finally:
            os.close(log)
        self.proc = _Forked(pid)
        self.pid = pid

    def result(self, timeout: float | None = None) -> Any:
        """Wait for the child and return what the call returned (raises as `run_isolated`)."""
        proc = self.proc
        try:
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                _kill_group(proc)  # type: ignore[arg-type]
                raise CaseTimeout(f"time limit of {timeout:g} s exceeded; worker killed") from None
            except BaseException:
                _kill_group(proc)  # type: ignore[arg-type]
                raise
            _kill_group(proc, wait=False)  # type: ignore[arg-type]
            if not self.result_path.exists():
                tail = _tail(self.log_path)
                raise WorkerCrashed(
                    "worker process died without a result "
                    f"({_exit_reason(255 if proc.returncode is None else proc.returncode)})"
                    + (f"; last output: {tail}" if tail else "")
                )
            outcome = pickle.loads(self.result_path.read_bytes())
        finally:
            self._tmp.cleanup()
        if outcome[0] == "ok":
            return outcome[1]
        _, remote_type, message, remote_tb = outcome
        raise WorkerError(remote_type, message, remote_tb)


def fork_child(fn: Callable[..., Any], args: Sequence[Any] = ()) -> ForkedChild:
    """Start ``fn(*args)`` in a fork of this process, as `run_isolated` starts a fresh one.

    The child starts with this process's modules already imported (no interpreter start-up
    and imports: about 0.5-0.7 s for a process that imports ``ocpkit.ocp``), in its own
    session and process group, dying with its parent, its output in a log whose tail a
    crash reports, as `run_isolated`'s children. It also starts with this process's state
    at the fork: fork from the thread that loads libraries (the main thread), never while
    another thread may be inside the dynamic loader, and before building anything large.
    POSIX only (``os.fork``).

    Returns
    -------
    ForkedChild
        Its ``pid``; ``result(timeout)`` waits and returns or raises as `run_isolated`.
    """
    return ForkedChild(fn, args)
