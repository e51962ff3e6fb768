"""Where isolated calls run: one fresh child process per call, on local threads or on Dask.

Used by the benchmark harness (one case per call) and the multi-start search (one batch
of starts per call).

The isolation primitive is `run_isolated`: it calls ``fn(*args)`` in a new Python process
started with ``subprocess`` (not ``multiprocessing``, so it also works inside daemonic Dask
worker processes), with a time limit. A child that exits without a result (``os._exit``, a
segfault in a solver, the out-of-memory killer) raises `WorkerCrashed`; one that runs past
the limit is killed and raises `CaseTimeout`. Either way the caller's process and its other
cases are unharmed, unlike a ``ProcessPoolExecutor`` that breaks for good on a dead worker.

Executors are ``concurrent.futures``-style objects with ``submit``, ``as_completed`` and
``shutdown``: `LocalExecutor` (a thread pool whose threads each wait on one child process)
and `DaskExecutor` (a ``dask.distributed.Client``; dask is the optional ``ocpkit[dask]``
extra and is imported only when asked for). Both run `run_isolated`, so a crash or a hang
is handled the same way on a laptop and on a cluster.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import pickle
import subprocess
import sys
import tempfile
import threading
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from ._validation import check_int

__all__ = [
    "WorkerCrashed",
    "CaseTimeout",
    "WorkerError",
    "run_isolated",
    "Executor",
    "LocalExecutor",
    "DaskExecutor",
    "make_executor",
    "THREAD_ENV",
]

# BLAS and OpenMP pinned to one thread in children: the spec measured 20-350 s solves with
# default multi-threaded OpenBLAS on 2 cores against 1-3 s pinned, and parallel cases would
# oversubscribe the cores. A value already set in the environment wins.
THREAD_ENV = (("OPENBLAS_NUM_THREADS", "1"), ("OMP_NUM_THREADS", "1"), ("MKL_NUM_THREADS", "1"))

_BOOTSTRAP = (
    "import pickle, sys\n"
    "sys.path[:] = pickle.load(sys.stdin.buffer)\n"
    "from ocpkit._parallel import _child_main\n"
    "sys.exit(_child_main(sys.stdin.buffer, sys.argv[1]))\n"
)
_LOG_TAIL = 1500


class WorkerCrashed(RuntimeError):
    """The child process died without returning a result."""


class CaseTimeout(TimeoutError):
    """The child process ran past its time limit and was killed."""


class WorkerError(RuntimeError):
    """``fn`` raised in the child; the child's exception type and traceback are attached.

    Attributes
    ----------
    remote_type : str
        Qualified name of the exception class raised in the child.
    remote_traceback : str
        The child's formatted traceback.
    """

    def __init__(self, remote_type: str, message: str, remote_traceback: str = "") -> None:
        # All three in ``args``, so the exception pickles (Dask sends it back to the client).
        super().__init__(remote_type, message, remote_traceback)
        self.remote_type = remote_type
        self.message = message
        self.remote_traceback = remote_traceback

    def __str__(self) -> str:
        return f"{self.remote_type}: {self.message}"


def _dumps(obj: Any) -> bytes:
    # cloudpickle (installed with dask) also pickles lambdas and functions of __main__,
    # which Dask users tend to write; plain pickle otherwise.
    try:
        import cloudpickle
    except ImportError:
        return pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return cloudpickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)


def _watch_parent(parent: int) -> None:
    # A child whose parent was killed (SIGKILL, a closed terminal) exits instead of
    # finishing a case nobody will read.
    import time

    while os.getppid() == parent:
        time.sleep(0.2)
    os._exit(70)


def _child_main(stream: Any, result_path: str) -> int:
    """Entry point of the child: read ``(parent pid, fn, args)``, write the outcome."""
    parent, fn, args = pickle.load(stream)
    return _run_child(parent, fn, args, result_path)


def _run_child(parent: int, fn: Callable[..., Any], args: Sequence[Any], result_path: str) -> int:
    """In the child: ``fn(*args)``, its outcome written to `result_path` (see `run_isolated`)."""
    from ._proctree import adopt_orphans, die_with_parent

    die_with_parent(parent)  # killed by the kernel with the parent, even inside C code
    adopt_orphans()  # a setsid grandchild stays in this tree, for `_kill_group`
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    outcome: tuple[Any, ...]  # ("ok", value) or ("error", type, message, traceback)
    try:
        outcome = ("ok", fn(*args))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, then re-raised there
        outcome = (
            "error",
            f"{type(exc).__module__}.{type(exc).__qualname__}",
            str(exc),
            traceback.format_exc(),
        )
    data = _dumps(outcome)
    tmp = result_path + ".part"
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, result_path)  # the parent sees a whole result or none
    return 0


def _kill_group(proc: subprocess.Popen, wait: bool = True) -> None:
    """SIGKILL the worker's whole tree (its process group, and descendants that left it
    with ``setsid``: `ocpkit._proctree.kill_tree`), then reap it.
    """
    from ._proctree import kill_tree

    kill_tree(proc.pid)
    if wait:
        proc.wait()


def _tail(path: Path) -> str:
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return ""
    text = text.strip()
    return text[-_LOG_TAIL:]


def _exit_reason(returncode: int) -> str:
    if returncode < 0:
        import signal

        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"killed by {name}"
    return f"exit code {returncode}"


def run_isolated(
    fn: Callable[..., Any],
    args: Sequence[Any] = (),
    *,
    timeout: float | None = None,
    env: Mapping[str, str] | None = None,
    started: Callable[[int], None] | None = None,
) -> Any:
    """Call ``fn(*args)`` in a fresh Python process and return its result.

    Parameters
    ----------
    fn : callable
        A picklable function (module-level, or anything cloudpickle can carry when it is
        installed). Its return value must be picklable.
    args : sequence
        Positional arguments, picklable.
    timeout : float, optional
        Wall-clock limit in seconds for the whole child, interpreter start included.
    env : mapping of str to str, optional
        Extra environment variables for the child, on top of this process's environment
        and `THREAD_ENV` (variables already set keep their values unless given here).
    started : callable, optional
        Called with the child's pid as soon as it runs (before ``fn`` starts), so that a
        watching thread can end it early: the child leads its own process group, which
        ``os.killpg(pid, signal.SIGKILL)`` ends; `run_isolated` then raises `WorkerCrashed`.

    Returns
    -------
    object
        What ``fn`` returned.

    Raises
    ------
    CaseTimeout
        The child ran past `timeout` and was killed.
    WorkerCrashed
        The child exited without a result; the message has its exit code and output tail.
    WorkerError
        ``fn`` raised; the message names the child's exception.
    """
    if timeout is not None and not timeout > 0:
        raise ValueError(f"`timeout` must be > 0 seconds or None, got {timeout!r}")
    child_env = dict(os.environ)
    for key, value in THREAD_ENV:
        child_env.setdefault(key, value)
    child_env.update(env or {})
    payload = pickle.dumps(list(sys.path)) + _dumps((os.getpid(), fn, tuple(args)))
    with tempfile.TemporaryDirectory(prefix="ocpkit-case-") as tmp:
        result_path = Path(tmp) / "result.pickle"
        log_path = Path(tmp) / "output.log"
        with open(log_path, "wb") as log:
            proc = subprocess.Popen(
                [sys.executable, "-c", _BOOTSTRAP, str(result_path)],
                stdin=subprocess.PIPE,
                stdout=log,
                stderr=subprocess.STDOUT,
                env=child_env,
                start_new_session=True,  # its own process group: a kill takes its children
            )
            assert proc.stdin is not None  # stdin=subprocess.PIPE
            try:
                if started is not None:
                    started(proc.pid)
                proc.stdin.write(payload)
                proc.stdin.close()
            except BrokenPipeError:
                pass  # the child died at once; its exit code tells why below
            except BaseException:
                _kill_group(proc)
                raise
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                raise CaseTimeout(f"time limit of {timeout:g} s exceeded; worker killed") from None
            except BaseException:
                _kill_group(proc)
                raise
            _kill_group(proc, wait=False)  # what the case left running (a solver's helper)
        if not result_path.exists():
            tail = _tail(log_path)
            raise WorkerCrashed(
                f"worker process died without a result ({_exit_reason(proc.returncode)})"
                + (f"; last output: {tail}" if tail else "")
            )
        outcome = pickle.loads(result_path.read_bytes())
    if outcome[0] == "ok":
        return outcome[1]
    _, remote_type, message, remote_tb = outcome
    raise WorkerError(remote_type, message, remote_tb)


class Executor(Protocol):
    """What the study runner needs from an executor (``concurrent.futures`` style)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """Schedule ``fn(*args, **kwargs)``; return a future with ``result()``."""

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        """Yield `futures` as they finish."""

    def shutdown(self, cancel: bool = False) -> None:
        """Release the executor's resources; with `cancel`, drop cases not yet started."""


class LocalExecutor:
    """Run submitted calls on at most `jobs` threads of this process.

    Submit `run_isolated` to get one child process per case: the threads only wait on
    their children, so `jobs` children run at once.

    Parameters
    ----------
    jobs : int
        Number of cases running at once (>= 1).
    """

    def __init__(self, jobs: int = 1) -> None:
        self.jobs = check_int(jobs, "jobs")
        self._pool = cf.ThreadPoolExecutor(max_workers=self.jobs, thread_name_prefix="ocpkit-bench")

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        """Schedule ``fn(*args, **kwargs)``; return a `concurrent.futures.Future`."""
        return self._pool.submit(fn, *args, **kwargs)

    def as_completed(self, futures: Iterable[cf.Future]) -> Iterator[cf.Future]:
        """Yield `futures` as they finish."""
        return cf.as_completed(list(futures))

    def shutdown(self, cancel: bool = False) -> None:
        """Wait for running calls; with `cancel`, drop the ones not yet started."""
        self._pool.shutdown(wait=True, cancel_futures=cancel)

    def __enter__(self) -> "LocalExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown(cancel=exc[0] is not None)

    def __repr__(self) -> str:
        return f"LocalExecutor(jobs={self.jobs})"


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise ImportError(
            "running a study on Dask needs the `dask` and `distributed` packages: "
            "pip install 'ocpkit[dask]'"
        ) from exc
    return distributed


class DaskExecutor:
    """Run submitted calls on a Dask distributed cluster.

    Parameters
    ----------
    client : str or dask.distributed.Client
        A scheduler address (``"tcp://host:8786"``), connected to and closed by this
        executor, or a client the caller owns (left open).

    Notes
    -----
    Calls are submitted with ``pure=False``, so equal arguments still run twice.
    """

    def __init__(self, client: Any) -> None:
        distributed = _import_distributed()
        self._distributed = distributed
        if isinstance(client, str):
            self.client = distributed.Client(client)
            self._owns = True
        elif isinstance(client, distributed.Client):
            self.client = client
            self._owns = False
        else:
            raise TypeError(
                "`client` must be a scheduler address (str) or a dask.distributed.Client, "
                f"got {type(client).__name__}"
            )

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Any:
        """Schedule ``fn(*args, **kwargs)`` on the cluster; return a Dask future."""
        return self.client.submit(fn, *args, pure=False, **kwargs)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        """Yield `futures` as they finish."""
        return iter(self._distributed.as_completed(list(futures)))

    def shutdown(self, cancel: bool = False) -> None:
        """Close the client if this executor opened it."""
        if self._owns:
            self.client.close()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    def __repr__(self) -> str:
        return f"DaskExecutor({self.client!r})"


def make_executor(jobs: int = 1, scheduler: Any = None) -> LocalExecutor | DaskExecutor:
    """The executor for a study: Dask when `scheduler` is given, local processes otherwise.

    Parameters
    ----------
    jobs : int
        Cases at once on this machine (ignored with a scheduler: the cluster decides).
    scheduler : str or dask.distributed.Client, optional
        A scheduler address or a client.
    """
    if scheduler is None:
        return LocalExecutor(jobs)
    return DaskExecutor(scheduler)
