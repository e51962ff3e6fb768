"""Multi-start search: many starts of one OCP, solved in parallel, and the distinct local
optima they reach.

`multistart` builds the starts (`starts`), runs them in worker processes on this machine
that claim one start after another from a shared queue (`queue`), or in batches on a Dask
cluster (`run`), and groups the converged solutions into optima (`result`).
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from ..._parallel import DaskExecutor
from ..._validation import check_bool, check_int, check_positive, check_seed
from ...errors import OptionError
from ..phases.trajectory import Trajectory
from ..problem import OCP
from ..solution.solution import Solution
from ..solvers.auto import AUTO
from ..solvers.base import Solver
from ..transcriptions.base import Transcription
from .queue import WorkQueue
from .result import COST_TOL, STATE_TOL, Failure, MultiStart, Optimum, group_optima
from .run import Outcome, pack, run_batch, unpack, with_problem
from .starts import DEFAULT_SPREAD, Start, make_starts, make_trajectory_starts

__all__ = [
    "COST_TOL",
    "DEFAULT_SPREAD",
    "DEFAULT_START_TIMEOUT",
    "STATE_TOL",
    "Failure",
    "MultiStart",
    "Optimum",
    "Start",
    "group_optima",
    "make_starts",
    "multistart",
]

#: Seconds one start may run in a worker before the worker is killed (and the start failed).
DEFAULT_START_TIMEOUT = 300.0
_CONNECT_TIMEOUT = 5.0


def _check_scheduler(scheduler: Any) -> None:
    """A scheduler address must parse and answer within a few seconds; a client must be one."""
    if scheduler is None:
        return
    if isinstance(scheduler, str):
        parts = urlsplit(scheduler if "://" in scheduler else f"tcp://{scheduler}")
        try:
            host, port = parts.hostname, parts.port
        except ValueError:
            host, port = None, None
        if not host or port is None:
            raise OptionError(f"`scheduler` must be an address like 'tcp://host:8786' or a "
                              f"dask.distributed.Client, got {scheduler!r}")
        try:
            probe = socket.create_connection((host, port), timeout=_CONNECT_TIMEOUT)
        except OSError as exc:
            raise OptionError(f"`scheduler` {scheduler!r} is not reachable ({exc}); start a "
                              f"Dask scheduler there, or leave `scheduler` out to run on "
                              f"local worker processes") from None
        with probe:
            if parts.scheme == "tcp":  # a Dask scheduler sends its handshake at once
                try:
                    greeting = probe.recv(1)
                except OSError:
                    greeting = b""
                if not greeting:
                    raise OptionError(
                        f"`scheduler` {scheduler!r} accepts connections but no Dask scheduler "
                        f"answers there (nothing within {_CONNECT_TIMEOUT:g} s)")
        return
    try:
        import distributed
    except ImportError:
        is_client = False
    else:
        is_client = isinstance(scheduler, distributed.Client)
    if not is_client:
        raise OptionError(f"`scheduler` must be an address like 'tcp://host:8786' or a "
                          f"dask.distributed.Client, got {type(scheduler).__name__}")


def _dask_slots(executor: DaskExecutor) -> int:
    try:
        info = executor.client.scheduler_info()
        return max(1, sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values()))
    except (OSError, KeyError, TypeError, ValueError, AttributeError):  # a count for batching only
        return 1


class _Progress:
    """Lines on stderr as the starts finish: at every tenth of the search, and at its end."""

    def __init__(self, n: int, enabled: bool) -> None:
        self.n, self.enabled = n, enabled
        self.done: set[int] = set()
        self.failed = 0
        self.shown = 0
        self.t0 = time.perf_counter()
        self._lock = threading.Lock()

    def __call__(self, outcome: Outcome) -> None:
        with self._lock:
            if outcome.index in self.done:
                return
            self.done.add(outcome.index)
            self.failed += outcome.kind != "ok"
            step = max(1, self.n // 10)
            if self.enabled and (len(self.done) >= self.shown + step or len(self.done) == self.n):
                self.shown = len(self.done)
                print(f"multistart: {len(self.done)}/{self.n} starts done, {self.failed} failed, "
                      f"{time.perf_counter() - self.t0:.1f} s", file=sys.stderr, flush=True)


def multistart(
    ocp: OCP | Trajectory,
    transcription: Transcription | Sequence[Transcription],
    n: int,
    *,
    seed: int | np.random.Generator = 0,
    solver: str | Solver = AUTO,
    solver_options: Mapping[str, Any] | None = None,
    guess: Solution | Mapping[str, Any] | None = None,
    spread: float = DEFAULT_SPREAD,
    scheduler: Any = None,
    workers: int | None = None,
    progress: bool = True,
    start_timeout: float | None = DEFAULT_START_TIMEOUT,
    cost_tol: float = COST_TOL,
    state_tol: float = STATE_TOL,
) -> MultiStart:
    """Solve `ocp` from `n` starts and list the distinct local optima they reach.

    Parameters
    ----------
    ocp : OCP or Trajectory
        The problem to solve from every start.
    transcription : Transcription or sequence of Transcription
        How to transcribe it: one transcription, or for a Trajectory one per phase.
    n : int
        Number of starts (>= 1). Start 0 is `guess` itself, so ``best`` is never worse than
        ``ocp.solve(transcription, solver, solver_options, guess)``.
    seed : int or numpy.random.Generator, optional
        The starts depend on it alone (and on the problem): the same seed gives the same
        starts, and the same optima wherever they run.
    solver, solver_options
        As for `OCP.solve` (``"auto"`` by default: each start falls back on its own).
    guess : Solution or dict, optional
        The guess the starts perturb (default: the OCP's default guess). For a Trajectory:
        a `TrajectorySolution` or one guess per phase, as `Trajectory.solve` takes.
    spread : float, optional
        Size of the random perturbations, a fraction of each state's and control's range
        (their bounds, else the guess's extent); default 0.25. See `make_starts`.
    scheduler : str or dask.distributed.Client, optional
        Run on this Dask cluster (``"tcp://host:8786"``) instead of local processes.
    workers : int, optional
        Local worker processes (default: one per core), or the number of batches on a
        cluster (default: its worker threads).
    progress : bool, optional
        Print a line to stderr at every tenth of the starts done (on a cluster: as its
        batches finish).
    start_timeout : float or None, optional
        Seconds one start may run before its worker is killed and the start counted as a
        ``"timeout"`` failure (default 300).
    cost_tol, state_tol : float, optional
        When two solutions are one optimum (see `COST_TOL`, `STATE_TOL`).

    Returns
    -------
    MultiStart
        ``best``, ``optima`` (each with ``cost``, ``solution``, ``count``), ``solutions``
        (one per start), ``failures`` and ``table()``.

    Raises
    ------
    ValueError
        `n` < 1, a negative `spread`, a non-positive `start_timeout`.
    DimensionError
        A `guess` of the wrong shape.
    OptionError
        An unreachable or malformed `scheduler`.

    Examples
    --------
    P1 (the unicycle around an obstacle) from its default guess and one routing on each side:

    >>> from ocpkit.bench.reference import p1_ocp
    >>> from ocpkit.ocp import MultipleShooting
    >>> ms = multistart(p1_ocp(), MultipleShooting(N=50, integrator="euler"), 3, workers=1,
    ...                 progress=False)
    >>> [(round(o.tf, 4), o.count) for o in ms.optima]   # the passages left and right
    [(14.5959, 1), (14.652, 2)]
    """
    if not isinstance(ocp, (OCP, Trajectory)):
        raise TypeError(f"`ocp` must be an ocpkit OCP or Trajectory, got {type(ocp).__name__}")
    if not isinstance(transcription, Transcription) and not isinstance(ocp, Trajectory):
        raise TypeError(f"`transcription` must be a Transcription (MultipleShooting(N=50), ...), "
                        f"got {type(transcription).__name__}")
    n = check_int(n, "n")
    if not isinstance(seed, np.random.Generator):
        checked = check_seed(seed)
        if checked is None:
            raise TypeError("`seed` must be an integer >= 0 or a numpy Generator, got None")
        seed = checked
    spread = check_positive(spread, "spread", strict=False)
    if workers is not None:
        workers = check_int(workers, "workers")
    if start_timeout is not None:
        start_timeout = check_positive(start_timeout, "start_timeout")
    cost_tol = check_positive(cost_tol, "cost_tol", strict=False)
    state_tol = check_positive(state_tol, "state_tol", strict=False)
    check_bool(progress, "progress")
    _check_scheduler(scheduler)
    options = dict(solver_options or {})
    problem = pack((_portable(ocp), transcription, solver, options or None))
    t0 = time.perf_counter()
    if scheduler is None:
        # The workers start now: their start-up and builds overlap this process's build.
        slots = min(workers or os.cpu_count() or 1, n)
        with WorkQueue(problem, slots, start_timeout) as queue:
            starts, shared = _make_starts(ocp, transcription, solver, options, n, seed,
                                          spread, guess)
            queue.publish([(s.index, s.guess) for s in starts])
            outcomes = queue.wait(_Progress(n, progress))
        where = f"{slots} local worker{'s' if slots > 1 else ''}"
    else:
        starts, shared = _make_starts(ocp, transcription, solver, options, n, seed, spread,
                                      guess)
        slots, where, outcomes = _on_dask(scheduler, workers, problem, starts, start_timeout,
                                          _Progress(n, progress))
    busy = [0.0] * slots
    for o in outcomes.values():
        if 0 <= o.slot < slots:
            busy[o.slot] += o.seconds
    return _assemble(starts, outcomes, seed, time.perf_counter() - t0, where, cost_tol, state_tol,
                     tuple(busy), shared)


def _make_starts(ocp: OCP | Trajectory, transcription: Any, solver: Any,
                 options: dict[str, Any], n: int, seed: Any, spread: float,
                 guess: Any) -> tuple[list[Start], tuple[Any, Any] | None]:
    """Build `ocp` here (checking solver, options, transcriptions) and make its starts.

    Also the model and NLP spec that the workers' solutions leave out (None for a
    Trajectory's, which keep theirs).
    """
    if isinstance(ocp, Trajectory):
        ocp.build(transcription, solver, options)
        trs = ocp.phase_transcriptions(transcription)
        return make_trajectory_starts(ocp, trs, n, seed, spread, guess), None
    nlp = ocp.build(transcription, solver, options)
    return make_starts(ocp, nlp, n, seed, spread, guess), (ocp.statement.model, nlp.spec)


def _on_dask(scheduler: Any, workers: int | None, problem: bytes, starts: list[Start],
             start_timeout: float | None,
             shown: _Progress) -> tuple[int, str, dict[int, Outcome]]:
    """Run the starts in batches (round robin) on a Dask cluster, each in isolated children."""
    try:
        executor = DaskExecutor(scheduler)
    except (OSError, TimeoutError) as exc:  # it answered, then the connection failed
        raise OptionError(f"`scheduler` {scheduler!r}: no Dask client could connect "
                          f"({type(exc).__name__}: {exc})") from None
    slots = min(workers or _dask_slots(executor), len(starts))
    where = f"dask {executor.client.scheduler.address}, {slots} batches"
    batches = [[(s.index, s.guess) for s in starts[k::slots]] for k in range(slots)]
    outcomes: dict[int, Outcome] = {}
    try:
        futures = {executor.submit(run_batch, problem, batch, start_timeout, None, k): batch
                   for k, batch in enumerate(batches) if batch}
        for future in executor.as_completed(list(futures)):
            try:
                got = future.result()
            except Exception as exc:  # noqa: BLE001 - a lost batch (a Dask worker died, KilledWorker) is data
                got = [Outcome(i, "crashed", f"batch lost: {type(exc).__name__}: {exc}")
                       for i, _ in futures[future]]
            for o in got:
                outcomes[o.index] = o
                shown(o)
    finally:
        executor.shutdown()
    return slots, where, outcomes


def _portable(problem: Any) -> Any:
    """A shallow copy of `problem` without its built NLPs (the workers build their own)."""
    return problem.unbuilt_copy()


def _assemble(starts: list[Start], outcomes: dict[int, Outcome], seed: Any, wall: float, where: str,
              cost_tol: float, state_tol: float, busy: tuple[float, ...],
              shared: tuple[Any, Any] | None) -> MultiStart:
    solutions: list[Solution | None] = []
    failures: list[Failure] = []
    for s in starts:
        o = outcomes[s.index]
        sol = unpack(o.solution) if o.solution is not None else None
        if sol is not None and shared is not None:
            sol = with_problem(sol, *shared)
        solutions.append(sol)
        if o.kind != "ok":
            failures.append(Failure(s.index, s.label, o.kind, o.reason, sol))
    optima = group_optima(solutions, cost_tol, state_tol)
    best = optima[0].solution if optima else None
    shown_seed = seed if not isinstance(seed, np.random.Generator) else "Generator"
    return MultiStart(best, optima, solutions, failures, tuple(s.label for s in starts),
                      shown_seed, wall, where, busy)

