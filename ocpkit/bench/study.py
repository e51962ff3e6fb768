"""Studies: problems x transcriptions x solvers, each case run in isolation and recorded.

`Study` expands its choices into `Case` objects, runs the cases that its result file does
not hold yet through an executor (`LocalExecutor` by default, Dask on request), each in a
fresh worker process with a time limit (`run_isolated`), and appends one record per case to
a JSON-lines `ResultStore` as it finishes. A crash, a hang or an exception becomes a failed
record with its reason; the study goes on. `run_case` is what runs in the worker (in
`.worker`): it builds the problem, solves it `repeats` times and measures.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from .._validation import check_int, check_positive
from ..errors import StoreError
from .executors import CaseTimeout, WorkerCrashed, WorkerError, make_executor, run_isolated
from .problems import Problem, resolve_problems
from .specs import method_label, normalize_spec
from .store import ResultStore
from .worker import RECORD_FIELDS, failure_record, run_case

__all__ = ["Case", "Study", "Progress", "case_key", "grid_study", "run_case", "run_isolated_case",
           "RECORD_FIELDS"]

#: Statuses of cases the harness (not the solver) failed; ``retry_failed`` re-runs them.
HARNESS_FAILURES = ("timeout", "crashed", "error")


def case_key(spec: Mapping[str, Any]) -> str:
    """A stable 16-hex-digit hash of a case spec (canonical JSON, sorted keys)."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class Case:
    """One problem, one transcription, one solver, solved `repeats` times.

    Parameters
    ----------
    problem : Problem
    transcription : tuple of (str, value) pairs
        The normalized transcription spec, as items (use `spec` for a dict).
    solver : str
    solver_options : tuple of (str, value) pairs
    repeats : int
    """

    problem: Problem
    transcription: tuple[tuple[str, Any], ...]
    solver: str = "ipopt"
    solver_options: tuple[tuple[str, Any], ...] = ()
    repeats: int = 1

    @classmethod
    def make(
        cls,
        problem: Problem,
        transcription: Mapping[str, Any],
        solver: str = "ipopt",
        solver_options: Mapping[str, Any] | None = None,
        repeats: int = 1,
    ) -> "Case":
        """A case from plain dicts (the spec is normalized)."""
        spec = normalize_spec(transcription)
        opts = dict(solver_options or {})
        json.dumps(opts)  # options must be JSON-able to enter the key and the record
        return cls(
            problem, tuple(spec.items()), str(solver), tuple(sorted(opts.items())),
            check_int(repeats, "repeats"),
        )

    @property
    def spec(self) -> dict[str, Any]:
        """The transcription spec, as a dict."""
        return dict(self.transcription)

    @property
    def options(self) -> dict[str, Any]:
        """The solver options, as a dict."""
        return dict(self.solver_options)

    @property
    def method(self) -> str:
        """The method label (``ms-rk4``)."""
        return method_label(self.spec)

    def identity(self) -> dict[str, Any]:
        """What identifies the case (and enters its key)."""
        return {
            "problem": self.problem.name,
            "transcription": self.spec,
            "solver": self.solver,
            "solver_options": self.options,
            "repeats": self.repeats,
        }

    @property
    def key(self) -> str:
        """Stable hash of `identity`, the resume key."""
        return case_key(self.identity())

    def describe(self) -> str:
        """One line for progress output."""
        return f"{self.problem.name} {self.method} N={self.spec['N']} {self.solver}"


class Progress:
    """Progress lines on a stream: case i of n, elapsed time, estimated time left.

    Parameters
    ----------
    total : int
        Cases to run.
    skipped : int
        Cases already in the result file.
    stream : text stream, optional
        Default ``sys.stderr``; None disables the output.
    """

    def __init__(self, total: int, skipped: int = 0, stream: TextIO | None = sys.stderr) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.stream = stream
        self.start = time.perf_counter()
        if stream is not None and skipped:
            print(f"[bench] {skipped} case(s) already in the result file, skipped", file=stream)

    @staticmethod
    def _clock(seconds: float) -> str:
        seconds = int(round(seconds))
        return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"

    def update(self, case: Case, record: Mapping[str, Any]) -> None:
        """Count a finished case and print its line."""
        self.done += 1
        self.failed += not record.get("success")
        if self.stream is None:
            return
        elapsed = time.perf_counter() - self.start
        left = elapsed / self.done * (self.total - self.done)
        outcome = str(record.get("status"))
        if record.get("success"):
            outcome += f" J={record['objective']:.6g} ({record['solve_time']:.3g} s)"
        elif record.get("reason"):
            outcome += f": {str(record['reason'])[:80]}"
        print(
            f"[bench] {self.done}/{self.total} elapsed {self._clock(elapsed)} "
            f"left ~{self._clock(left)} | {case.describe()}: {outcome}",
            file=self.stream,
            flush=True,
        )


class Study:
    """A benchmark study: every problem with every transcription and solver.

    Parameters
    ----------
    problems : sequence of str or Problem, optional
        Built-in problem names and user `Problem` objects; all built-ins when omitted.
    transcriptions : sequence of mapping
        Transcription specs with ``N`` (see `grid` for labels times meshes).
    solvers : sequence of str
        Solver names, as `OCP.solve` takes them.
    repeats : int
        Solves per case (the solve time is their median).
    timeout : float
        Time limit of one case in seconds, worker start and all repeats included.
    solver_options : mapping of str to mapping, optional
        Options per solver name.
    """

    def __init__(
        self,
        problems: Sequence[str | Problem] | None = None,
        transcriptions: Sequence[Mapping[str, Any]] = ({"method": "ms", "N": 50},),
        solvers: Sequence[str] = ("ipopt",),
        *,
        repeats: int = 3,
        timeout: float = 120.0,
        solver_options: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> None:
        self.problems = resolve_problems(problems)
        if isinstance(transcriptions, Mapping):
            raise TypeError("`transcriptions` must be a sequence of specs, got one mapping")
        self.transcriptions = [normalize_spec(t) for t in transcriptions]
        if isinstance(solvers, str):
            solvers = [solvers]
        for s in solvers:
            if not isinstance(s, str):
                raise TypeError(f"`solvers` entries must be names (str), got {s!r}")
        self.solvers = list(dict.fromkeys(solvers))
        self.repeats = check_int(repeats, "repeats")
        self.timeout = check_positive(timeout, "timeout")
        self.solver_options = {k: dict(v) for k, v in (solver_options or {}).items()}
        unknown = set(self.solver_options) - set(self.solvers)
        if unknown:
            raise ValueError(f"`solver_options` names solvers not in `solvers`: {sorted(unknown)}")
        if not (self.problems and self.transcriptions and self.solvers):
            raise ValueError("a study needs at least one problem, transcription and solver")

    def cases(self) -> list[Case]:
        """All cases, problem-major, in a fixed order."""
        return [
            Case.make(p, t, s, self.solver_options.get(s), self.repeats)
            for p in self.problems
            for t in self.transcriptions
            for s in self.solvers
        ]

    def pending(self, store: ResultStore, retry_failed: bool = False) -> list[Case]:
        """The cases `store` does not hold yet (and, with `retry_failed`, harness failures)."""
        done = store.load()
        return [
            c for c in self.cases()
            if c.key not in done
            or (retry_failed and done[c.key].get("status") in HARNESS_FAILURES)
        ]

    def run(
        self,
        out: str | Path | ResultStore,
        *,
        jobs: int = 1,
        scheduler: Any = None,
        executor: Any = None,
        progress: TextIO | None = sys.stderr,
        retry_failed: bool = False,
        runner: Callable[[Case], dict[str, Any]] = run_case,
    ) -> list[dict[str, Any]]:
        """Run the cases not yet in the result file; return the study's records.

        Parameters
        ----------
        out : str, Path or ResultStore
            The JSON-lines file, or a folder for ``results.jsonl``.
        jobs : int
            Cases at once on local processes.
        scheduler : str or dask.distributed.Client, optional
            Run on Dask instead (needs the ``ocpkit[dask]`` extra).
        executor : object, optional
            An executor with ``submit``, ``as_completed``, ``shutdown`` (overrides `jobs`
            and `scheduler`; left open).
        progress : text stream or None
            Where progress lines go (default stderr).
        retry_failed : bool
            Also re-run cases recorded as timeout, crashed or error.
        runner : callable
            ``runner(case) -> record``, run in the worker (default `run_case`).

        Returns
        -------
        list of dict
            One record per case of the study that the file holds, in `cases` order.

        Raises
        ------
        StoreError
            The results folder is read-only or the disk full: one line naming the folder;
            the cases finished before stay in the file (run again to resume), the one that
            could not be written is in the error's ``unsaved``.
        """
        store = out if isinstance(out, ResultStore) else ResultStore(out)
        with store.locked(progress):
            store.repair()
            self._run_pending(store, jobs, scheduler, executor, progress, retry_failed, runner)
        return self.results(store)

    def _run_pending(self, store: ResultStore, jobs: int, scheduler: Any, executor: Any,
                     progress: TextIO | None, retry_failed: bool,
                     runner: Callable[[Case], dict[str, Any]]) -> None:
        todo = self.pending(store, retry_failed)
        total = len(self.cases())
        bar = Progress(len(todo), total - len(todo), progress)
        own = executor is None
        if todo:
            ex = make_executor(jobs, scheduler) if own else executor
            interrupted = True
            try:
                futures = {
                    ex.submit(run_isolated_case, runner, case, self.timeout): case
                    for case in todo
                }
                for fut in ex.as_completed(futures):
                    case = futures[fut]
                    record = _outcome(case, fut)
                    try:
                        store.append(record)
                    except StoreError as exc:  # the finished ones stay in the file
                        exc.unsaved.append(record)
                        raise
                    bar.update(case, record)
                interrupted = False
            finally:
                if own:
                    ex.shutdown(cancel=interrupted)

    def results(self, out: str | Path | ResultStore) -> list[dict[str, Any]]:
        """The study's records held by a result file, in `cases` order."""
        store = out if isinstance(out, ResultStore) else ResultStore(out)
        done = store.load()
        return [done[c.key] for c in self.cases() if c.key in done]

    def __repr__(self) -> str:
        return (
            f"Study({len(self.problems)} problems x {len(self.transcriptions)} transcriptions "
            f"x {len(self.solvers)} solvers, repeats={self.repeats})"
        )


def run_isolated_case(runner: Callable[[Case], dict[str, Any]], case: Case,
                      timeout: float) -> dict[str, Any]:
    """`runner(case)` in a fresh process; a timeout, crash or exception becomes a record.

    This is what executors run, so that a failed case is a result, not an error, to them
    (Dask would log an error and might retry it).
    """
    try:
        record = run_isolated(runner, (case,), timeout=timeout)
    except CaseTimeout as exc:
        return failure_record(case, "timeout", str(exc))
    except WorkerCrashed as exc:
        return failure_record(case, "crashed", str(exc))
    except WorkerError as exc:
        return failure_record(case, "error", str(exc))
    if not isinstance(record, Mapping) or record.get("key") != case.key:
        return failure_record(case, "error",
                              f"runner returned {type(record).__name__}, not this case's record")
    return dict(record)


def _outcome(case: Case, future: Any) -> dict[str, Any]:
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - an executor's own failure (a lost Dask worker) is data too
        return failure_record(case, "error", f"{type(exc).__name__}: {exc}")


def grid_study(
    problems: Sequence[str | Problem] | None,
    methods: Iterable[str | Mapping[str, Any]],
    meshes: Iterable[int],
    solvers: Sequence[str] = ("ipopt",),
    **kwargs: Any,
) -> Study:
    """A `Study` over method labels (``"ms-rk4"``) times meshes (values of N)."""
    from .specs import grid

    return Study(problems, grid(methods, meshes), solvers, **kwargs)
