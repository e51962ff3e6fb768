"""A solver call run in a forked child under a time limit, for solvers that can spin forever.

fatrop can spin in its inertia correction (``IpSearchDirImpl::compute_search_dir``) once a
derivative is NaN or inf at an iterate whose values are finite: the regularization grows
without bound, ``max_iter`` is never reached, signals are not served and CasADi's fatrop
interface calls no iteration callback that could stop it (`ocpkit.ocp.solvers.sanitize`
removes the other causes). Nothing inside the process can end such a call, so the call runs
in a child made with ``fork`` (it shares the built solver, nothing is rebuilt); the parent
waits for its result on a pipe and, past the limit, kills the child and raises
`SolverHang`, a ``RuntimeError`` that the solve turns into ``success=False`` with the
reason as its message.

Only the solves of an NLP where a NaN or inf can appear at all run so
(`ocpkit.ocp.solvers.hazard`, asked by ``NLP.watchdog_reason``): the fork costs 1 to 90 ms
by the size of the process, a solve of P1 about 1 ms.

Where ``fork`` is not available (not POSIX) the call runs in this process, unguarded.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["SolverHang", "WATCHDOG_SECONDS", "WATCHDOG_STATUS", "needs_watchdog",
           "watchdog_limit", "guarded_call", "read_result", "hang_message"]

#: The limit [s] of a watched call of a small NLP: a hanging fatrop call ends in a named
#: failure within about this long. A stage-wise OCP that fatrop solves takes well under a
#: second here (P1 at N = 3200, 16,000 variables: about 0.5 s), so the margin is wide.
WATCHDOG_SECONDS = 8.0
#: Added to the limit per NLP variable [s] (`watchdog_limit`), so that a large NLP on a busy
#: machine is not stopped: 1 ms a variable is some 30 times fatrop's own pace.
WATCHDOG_SECONDS_PER_VARIABLE = 1e-3

#: The status of a solve the watchdog stopped.
WATCHDOG_STATUS = "Watchdog_Timeout"

_WATCHED_PLUGINS = frozenset({"fatrop"})


class SolverHang(RuntimeError):
    """A watched solver call did not return within its limit (and its process was killed)."""


def needs_watchdog(plugin: str | None) -> bool:
    """Whether calls of the ``nlpsol`` plugin `plugin` run under `guarded_call`."""
    return plugin in _WATCHED_PLUGINS and hasattr(os, "fork") and sys.platform != "win32"


def watchdog_limit(n_variables: int) -> float:
    """The limit [s] of a watched call on an NLP of `n_variables` variables."""
    return WATCHDOG_SECONDS + WATCHDOG_SECONDS_PER_VARIABLE * max(int(n_variables), 0)


def _child(write_fd: int, call: Callable[[], Any]) -> None:
    code = 0
    try:
        try:
            payload = pickle.dumps(("ok", call()), protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException as exc:  # sent to the parent, which raises it there
            payload = pickle.dumps(("error", type(exc).__name__, str(exc)))
        view = memoryview(payload)
        os.write(write_fd, len(payload).to_bytes(8, "little"))
        while view:
            view = view[os.write(write_fd, view):]
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def read_result(read_fd: int, deadline: float) -> bytes | None:
    """The child's payload, or None when the deadline passes first."""
    chunks: list[bytes] = []
    need: int | None = None
    got = 0
    header = b""
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        ready, _, _ = select.select([read_fd], [], [], left)
        if not ready:
            return None
        data = os.read(read_fd, 1 << 20)
        if not data:  # the child ended without a full answer
            raise SolverHang("the solver's process ended without a result "
                             "(it crashed inside the solver)")
        if need is None:
            header += data
            if len(header) < 8:
                continue
            need = int.from_bytes(header[:8], "little")
            data = header[8:]
        chunks.append(data)
        got += len(data)
        if got >= need:
            return b"".join(chunks)


def hang_message(name: str, seconds: float) -> str:
    """The message of a watched call of solver `name` stopped after `seconds`."""
    return (f"{name} did not return within {seconds:.3g} s and was stopped (watchdog): it "
            "spins when a derivative is NaN or inf at an iterate; check the model where the "
            "iterates go (sqrt, log or a power of a quantity that can reach 0 or below)")


def guarded_call(call: Callable[[], Any], seconds: float = WATCHDOG_SECONDS,
                 name: str = "the solver") -> Any:
    """Return ``call()``, run in a forked child that is killed after `seconds`.

    Parameters
    ----------
    call : callable
        Takes no argument; its result must pickle (numpy arrays, dicts of numbers).
    seconds : float
        The limit [s].
    name : str
        The solver's name, for the message.

    Returns
    -------
    Any
        What `call` returned in the child.

    Raises
    ------
    SolverHang
        When the child has not answered within `seconds` (it is killed), or died.
    RuntimeError
        When `call` raised in the child: the same message.
    """
    read_fd, write_fd = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        os.close(read_fd)
        _child(write_fd, call)
    os.close(write_fd)
    payload = None
    try:
        payload = read_result(read_fd, time.monotonic() + seconds)
    finally:
        os.close(read_fd)
        if payload is None:  # timed out, died, or the parent was interrupted
            os.kill(pid, signal.SIGKILL)  # a zombie until waitpid: always there
            os.waitpid(pid, 0)
    if payload is None:
        raise SolverHang(hang_message(name, seconds))
    # The child's exit (freeing its copy of the address space) takes milliseconds: reap it
    # on a thread rather than wait for it here.
    threading.Thread(target=os.waitpid, args=(pid, 0), daemon=True).start()
    result = pickle.loads(payload)  # noqa: S301 - our own child's bytes
    if result[0] == "error":
        raise RuntimeError(result[2])
    return result[1]
