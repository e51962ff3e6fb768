"""Where the starts run: batches of starts in isolated worker processes.

Each batch runs in one fresh child process (`ocpkit._parallel.run_isolated`), which unpickles
the OCP, builds its NLP once and solves every start of the batch from its own guess (a new
guess rebuilds nothing). The child records each start's outcome in a folder as it goes; the
caller's thread (a local thread or a Dask task) watches that folder and kills the child when
one start runs past its time limit. That start becomes a failure with its reason, and a new
child takes the batch's remaining starts: a hang or a crash never stops the search.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import signal
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca

from ..._casadi.background import JIT_CACHED, JIT_ENV, auto_enabled
from ..._parallel import CaseTimeout, WorkerCrashed, WorkerError, _dumps, run_isolated

__all__ = ["Outcome", "pack", "run_batch", "solve_one", "unpack", "with_problem"]

_POLL = 0.05
#: Seconds a child may take to start, unpickle and build before its first start.
BUILD_ALLOWANCE = 120.0


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What one start gave: a solution (converged or not), or a failure without one.

    Attributes
    ----------
    index : int
    kind : str
        ``"ok"``, ``"not-converged"``, ``"error"`` (an exception in the solve), ``"timeout"``
        or ``"crashed"``.
    reason : str
    solution : bytes or None
        The pickled `Solution` (CaSaDi objects inside, so pickled in its context).
    worker_pid : int or None
    seconds : float
        Wall time of the solve in the worker (0 where the start did not return).
    slot : int
        Which worker slot (a local worker, or a batch on a cluster) ran it.
    """

    index: int
    kind: str
    reason: str
    solution: bytes | None = None
    worker_pid: int | None = None
    seconds: float = 0.0
    slot: int = 0


def pack(obj: Any) -> bytes:
    """Pickle `obj` with its CasADi symbols and functions (cloudpickle where installed)."""
    with ca.global_pickle_context():
        return _dumps(obj)


def unpack(blob: bytes) -> Any:
    """The inverse of `pack`."""
    with ca.global_unpickle_context():
        return pickle.loads(blob)


def _write(path: Path, data: bytes) -> None:
    tmp = path.with_suffix(".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _portable_solution(sol: Any, top: bool = True) -> Any:
    """`sol` without the weak reference to its NLP (a trajectory's: its phases').

    An OCP's solution also leaves out its model and its problem's CasADi functions, the
    same for every start (deserializing them was most of the caller's time per start):
    `with_problem` puts the caller's own back.
    """
    if hasattr(sol, "phases"):
        return dataclasses.replace(sol, phases=[_portable_solution(p, False)
                                                for p in sol.phases])
    if not top or sol._problem is None:
        return dataclasses.replace(sol, _nlp=None)
    return dataclasses.replace(sol, _nlp=None, model=None, _problem=(None, sol._problem[1]))


def with_problem(sol: Any, model: Any, spec: Any) -> Any:
    """`sol` (unpacked) with the `model` and NLP `spec` that `_portable_solution` left out."""
    problem = getattr(sol, "_problem", None)
    if problem is None or problem[0] is not None:
        return sol  # a trajectory's solution, or one that kept them
    return dataclasses.replace(sol, model=model, _problem=(spec, problem[1]))


def solve_one(problem: tuple[Any, Any, Any, Any], index: int, guess: Any, slot: int) -> Outcome:
    """In a worker: solve start `index` of the unpacked `problem` from `guess`."""
    ocp, transcription, solver, options = problem
    t0 = time.perf_counter()
    try:
        sol = ocp.solve(transcription, solver=solver, solver_options=options, guess=guess)
    except Exception as exc:  # noqa: BLE001 - a start's error is data, the search goes on
        return Outcome(index, "error", f"{type(exc).__name__}: {exc}", None, os.getpid(),
                       time.perf_counter() - t0, slot)
    seconds = time.perf_counter() - t0
    kind = "ok" if sol.success else "not-converged"
    reason = "" if sol.success else f"{sol.status}: {sol.message}"
    return Outcome(index, kind, reason, pack(_portable_solution(sol)), os.getpid(), seconds,
                   slot)


def worker_jit() -> None:
    """In a worker process: ``jit="auto"`` uses cached libraries but compiles nothing
    (``$OCPKIT_JIT=cached``): a compile would take a core from the search (64 P3 starts on 2
    workers: 1.35x one worker's throughput with a compile beside them, 1.75x without).
    """
    if auto_enabled():
        os.environ[JIT_ENV] = JIT_CACHED


def _solve_starts(problem: bytes, starts: list[tuple[int, Any]], folder: str, slot: int) -> int:
    """In the child: build once, solve each start, record each outcome in `folder`."""
    worker_jit()
    unpacked = unpack(problem)
    out = Path(folder)
    for index, guess in starts:
        _write(out / "current", pickle.dumps((index, time.time(), os.getpid())))
        outcome = solve_one(unpacked, index, guess, slot)
        _write(out / f"{index}.outcome", pickle.dumps(outcome))
    return len(starts)


def _kill_child(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)  # the child leads its own process group
    except (ProcessLookupError, PermissionError):
        return  # it finished (and its group is gone) between the check and the kill


def _collect(folder: Path, outcomes: dict[int, Outcome]) -> None:
    for path in folder.glob("*.outcome"):
        o = pickle.loads(path.read_bytes())
        outcomes[o.index] = o


def _report_new(folder: Path, seen: set[int], report: Callable[[Outcome], None] | None) -> None:
    """Call `report` once for every outcome recorded in `folder` since the last call."""
    if report is None:
        return
    for path in folder.glob("*.outcome"):
        index = int(path.stem)
        if index not in seen:
            seen.add(index)
            report(pickle.loads(path.read_bytes()))


def run_batch(problem: bytes, starts: list[tuple[int, Any]], start_timeout: float | None,
              report: Callable[[Outcome], None] | None = None, slot: int = 0) -> list[Outcome]:
    """Solve `starts` (``(index, guess)`` pairs) in child processes; one outcome per start.

    Parameters
    ----------
    problem : bytes
        ``pack((ocp, transcription, solver, solver_options))``.
    starts : list of (int, guess)
        The starts to solve: each start's index in the search and its guess (a dict, as
        `make_starts` makes them).
    start_timeout : float or None
        Seconds one start may run before its child is killed.
    report : callable, optional
        Called with each start's outcome as it is recorded (progress, on this machine).
    slot : int, optional
        The batch's number, recorded in its outcomes.

    Returns
    -------
    list of Outcome, in the order of `starts`
    """
    outcomes: dict[int, Outcome] = {}
    remaining = list(starts)
    while remaining:
        with tempfile.TemporaryDirectory(prefix="ocpkit-multistart-") as tmp:
            folder = Path(tmp)
            box: dict[str, BaseException] = {}
            limit = None if start_timeout is None else BUILD_ALLOWANCE + start_timeout * len(
                remaining)

            def target(todo=remaining, folder=folder, limit=limit, box=box) -> None:
                try:
                    run_isolated(_solve_starts, (problem, todo, str(folder), slot),
                                 timeout=limit)
                except BaseException as exc:  # noqa: BLE001 - handed to the watching thread
                    box["error"] = exc

            runner = threading.Thread(target=target, daemon=True)
            runner.start()
            killed: tuple[int, float] | None = None
            seen: set[int] = set()
            while runner.is_alive():
                runner.join(_POLL)
                _report_new(folder, seen, report)
                current = folder / "current"
                if start_timeout is None or killed is not None or not current.exists():
                    continue
                try:
                    index, began, pid = pickle.loads(current.read_bytes())
                except (OSError, EOFError, pickle.UnpicklingError):
                    continue
                if (time.time() - began > start_timeout
                        and not (folder / f"{index}.outcome").exists()):
                    killed = (index, time.time() - began)
                    _kill_child(pid)
            runner.join()
            started = (folder / "current").exists()
            _report_new(folder, seen, report)
            _collect(folder, outcomes)
        left = [s for s in remaining if s[0] not in outcomes]
        error = box.get("error")
        if not left:
            break
        if error is None:  # the child returned without recording some starts: cannot happen
            error = WorkerCrashed("worker process returned without recording its starts")
        culprit = killed[0] if killed is not None else left[0][0]
        if not started and killed is None:
            # The child died before its first start (unpickling, building): all fail.
            for index, _ in left:
                outcomes[index] = Outcome(index, "crashed",
                                          f"worker failed before its first start: {error}",
                                          slot=slot)
            break
        if killed is not None:
            kind = "timeout"
            reason = f"start ran past its time limit of {start_timeout:g} s; worker killed"
        elif isinstance(error, CaseTimeout):
            kind, reason = "timeout", f"worker ran past its time limit: {error}"
        elif isinstance(error, WorkerError):
            # The child failed outside a solve (unpickling, building): every start fails.
            for index, _ in left:
                outcomes[index] = Outcome(index, "error", str(error), slot=slot)
            break
        else:
            kind, reason = "crashed", str(error)
        outcomes[culprit] = Outcome(culprit, kind, reason, slot=slot)
        if report is not None:
            report(outcomes[culprit])
        remaining = [s for s in left if s[0] != culprit]
    return [outcomes[i] for i, _ in starts]
