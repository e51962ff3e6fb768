"""A long-lived forked child that runs one solver's calls under the watchdog's time limit.

`ocpkit.ocp.solvers.watchdog.guarded_call` forks a child for every call: the fork of a
large Python process and the child's exit cost 10-20 ms a call on this project's test
machine, more than a whole fatrop solve of a small NLP (P1 at N = 50: fatrop 7 ms in this
process, 30 ms forked per call). A `WatchedWorker` forks once, at its first call, and keeps
the child: each call sends the inputs down one pipe and waits for the result on another,
for at most the limit. Past the limit (a solver spinning forever) or when the child died,
the child is killed and `SolverHang` raised, as `guarded_call` does; the next call forks a
new child. The child holds its own copy of the solver (made before the fork, so nothing is
built again) and ends when the worker is collected, stopped, or its parent process is gone.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import sys
import time
import weakref
from collections.abc import Callable
from typing import Any

from .watchdog import SolverHang, hang_message, read_result

__all__ = ["WatchedWorker"]

#: How often [s] a waiting child checks that its parent is still there.
_PARENT_CHECK = 1.0


def _send(fd: int, payload: bytes) -> None:
    view = memoryview(len(payload).to_bytes(8, "little") + payload)
    while view:
        view = view[os.write(fd, view):]


def _receive(fd: int, parent: int) -> bytes | None:
    """One framed message from `fd`; None at the end of the pipe or when the parent is gone."""
    buf = b""
    need: int | None = None
    while need is None or len(buf) < need + 8:
        ready, _, _ = select.select([fd], [], [], _PARENT_CHECK)
        if not ready:
            if os.getppid() != parent:
                return None
            continue
        data = os.read(fd, 1 << 20)
        if not data:
            return None
        buf += data
        if need is None and len(buf) >= 8:
            need = int.from_bytes(buf[:8], "little")
    return buf[8:8 + need]


def _serve(read_fd: int, write_fd: int, call: Callable[[Any], Any], parent: int) -> None:
    """The child's loop: inputs in, ``call(inputs)`` out, until the pipe ends."""
    code = 0
    try:
        while True:
            msg = _receive(read_fd, parent)
            if msg is None:
                break
            try:
                payload = pickle.dumps(("ok", call(pickle.loads(msg))),  # noqa: S301
                                       protocol=pickle.HIGHEST_PROTOCOL)
            except BaseException as exc:  # sent to the parent, which raises it there
                payload = pickle.dumps(("error", type(exc).__name__, str(exc)))
            _send(write_fd, payload)
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def _stop(pid: int, fds: tuple[int, int], owner: int) -> None:
    if os.getpid() != owner:  # a copy of the worker in a forked process: not its child
        return
    for fd in fds:
        try:
            os.close(fd)
        except OSError:
            pass
    try:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    except (OSError, ChildProcessError):
        pass


class WatchedWorker:
    """A forked child that runs ``call(inputs)`` for this process, one call at a time.

    Parameters
    ----------
    call : callable
        ``call(inputs) -> result``; inputs and result must pickle (dicts of arrays).
    name : str
        The solver's name, for messages.
    """

    def __init__(self, call: Callable[[Any], Any], name: str = "the solver") -> None:
        self.call = call
        self.name = name
        self._pid: int | None = None
        self._fds: tuple[int, int] = (-1, -1)
        self._owner = -1
        self._finalizer: weakref.finalize | None = None

    @property
    def alive(self) -> bool:
        """Whether a child is running."""
        return self._pid is not None

    def _start(self) -> None:
        down_r, down_w = os.pipe()
        up_r, up_w = os.pipe()
        parent = os.getpid()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            os.close(down_w)
            os.close(up_r)
            _serve(down_r, up_w, self.call, parent)
        os.close(down_r)
        os.close(up_w)
        self._pid, self._fds, self._owner = pid, (down_w, up_r), parent
        self._finalizer = weakref.finalize(self, _stop, pid, self._fds, parent)

    def stop(self) -> None:
        """End the child (the next call starts a new one)."""
        if self._finalizer is not None:
            self._finalizer()
        self._pid, self._finalizer = None, None

    def __call__(self, inputs: Any, seconds: float) -> Any:
        """``call(inputs)`` in the child, within `seconds`.

        Raises
        ------
        SolverHang
            When the child has not answered within `seconds` or died (it is stopped).
        RuntimeError
            When `call` raised in the child: the same message.
        """
        if self._pid is not None and self._owner != os.getpid():  # inherited by a fork
            self._pid, self._finalizer = None, None
        if self._pid is None:
            self._start()
        try:
            _send(self._fds[0], pickle.dumps(inputs, protocol=pickle.HIGHEST_PROTOCOL))
            payload = read_result(self._fds[1], time.monotonic() + seconds)
        except (OSError, SolverHang):
            self.stop()
            raise SolverHang("the solver's process ended without a result "
                             "(it crashed inside the solver)") from None
        if payload is None:
            self.stop()
            raise SolverHang(hang_message(self.name, seconds))
        result = pickle.loads(payload)  # noqa: S301 - our own child's bytes
        if result[0] == "error":
            raise RuntimeError(result[2])
        return result[1]
