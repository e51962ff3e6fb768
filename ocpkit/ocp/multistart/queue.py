"""Local workers that claim starts from a shared queue (work stealing).

`WorkQueue` starts one isolated child process per worker slot at once, before the caller
has built its own NLP or made the starts, so the children's NLP builds overlap the caller's.
On POSIX a child is a fork of the caller (`ocpkit._forked.fork_child`, in the caller's
thread): it starts with ocpkit and CasADi imported, where a fresh interpreter took 0.5-0.7 s
to import them (64 P3 starts on 2 workers: busy fractions 0.67 -> 0.85, throughput 1.48-1.73x
-> 1.80x one worker's, ``benchmarks/multistart.py``); elsewhere a fresh interpreter
(`ocpkit._parallel.run_isolated`). Each child (`_serve`) unpickles the OCP, builds its
NLP, waits for the starts to be published, then claims the next unclaimed start (a counter
in a shared folder, under an exclusive file lock), solves it, records its outcome and claims
again until none is left: the workers stay busy to the end, and a slow start holds up no
other one.

The caller's thread watches every child. A start that runs past its time limit has its
child killed; a child that dies (a crash in a solver, ``os._exit``) leaves the start it had
claimed as a failure with the reason. Either way a fresh child takes the slot and claims
on. A child that fails before its first claim (unpickling, building) is not replaced, as it
would fail again; the starts no worker could claim are failures with that reason.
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

from ..._forked import fork_child
from ..._parallel import WorkerError, run_isolated
from .run import BUILD_ALLOWANCE, Outcome, pack, solve_one, unpack, worker_jit

__all__ = ["WorkQueue"]

_POLL = 0.02  # the caller's watch, seconds
_WAIT = 0.005  # a built child's wait for the starts, seconds
_STARTS, _LOCK, _STOP = "starts.pickle", "lock", "stop"


def _write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)  # readers see the whole file or none


def _outcome_path(folder: Path, index: int) -> Path:
    return folder / f"{index}.outcome"


def _current_path(folder: Path, slot: int) -> Path:
    return folder / f"slot{slot}.current"


def _ready_path(folder: Path, slot: int) -> Path:
    return folder / f"slot{slot}.ready"


def _claim(folder: Path, lock: int, indices: list[int], slot: int) -> int | None:
    """The position in `indices` of the next start nobody has claimed, or None.

    `lock` is the open file descriptor of the folder's lock file, which also holds the
    counter (8 bytes). Under an exclusive lock on it: the claim is written to this slot's
    ``current`` file (with the time and this process's pid, for the caller's watch) before
    the counter moves on, and a start that already has an outcome (a failure the caller
    recorded) is skipped.
    """
    import fcntl  # POSIX; imported here so that the module imports everywhere

    fcntl.flock(lock, fcntl.LOCK_EX)
    try:
        raw = os.pread(lock, 8, 0)
        position = int.from_bytes(raw, "little") if len(raw) == 8 else 0
        while position < len(indices) and _outcome_path(folder, indices[position]).exists():
            position += 1
        if position >= len(indices):
            return None
        _write(_current_path(folder, slot),
               pickle.dumps((indices[position], time.time(), os.getpid())))
        os.pwrite(lock, (position + 1).to_bytes(8, "little"), 0)
        return position
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)


def _serve(problem: bytes, folder: str, slot: int) -> int:
    """In the child: build the NLP, then solve the starts it claims until none is left."""
    out = Path(folder)
    if (out / _STOP).exists():
        return 0
    worker_jit()
    unpacked = unpack(problem)
    ocp, transcription, solver, options = unpacked
    ocp.build(transcription, solver, options)  # while the caller builds its own
    _write(_ready_path(out, slot), b"")
    while not (out / _STARTS).exists():
        if (out / _STOP).exists():
            return 0
        time.sleep(_WAIT)
    starts: list[tuple[int, Any]] = unpack((out / _STARTS).read_bytes())
    indices = [index for index, _ in starts]
    solved = 0
    lock = os.open(out / _LOCK, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        while (position := _claim(out, lock, indices, slot)) is not None:
            index, guess = starts[position]
            outcome = solve_one(unpacked, index, guess, slot)
            _write(_outcome_path(out, index), pickle.dumps(outcome))
            solved += 1
    finally:
        os.close(lock)
    return solved


def _kill(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)  # the child leads its own process group
    except (ProcessLookupError, PermissionError):
        return  # it exited (and its group is gone) between the check and the kill


def _read_current(folder: Path, slot: int) -> tuple[int, float, int] | None:
    try:
        index, began, pid = pickle.loads(_current_path(folder, slot).read_bytes())
    except (OSError, EOFError, pickle.UnpicklingError):
        return None
    return int(index), float(began), int(pid)


@dataclasses.dataclass
class _Slot:
    """One worker slot: its current child and what became of the ones before."""

    number: int
    thread: threading.Thread | None = None
    pid: int | None = None
    spawned: float = 0.0
    error: BaseException | None = None
    killed: str | None = None  # why this side killed the current child
    killed_start: int | None = None  # the start it was killed for
    finished: bool = False
    fatal: tuple[str, str] | None = None  # (kind, reason): it failed before its first claim


class WorkQueue:
    """Worker processes on this machine that claim starts from one queue.

    The workers start (and build their NLPs) at construction; `publish` hands them the
    starts, `wait` watches them until every start has an outcome, `close` ends them. Use it
    as a context manager, so that an exception in between (a bad guess found while the
    starts are made) leaves no process behind.

    Parameters
    ----------
    problem : bytes
        ``pack((ocp, transcription, solver, solver_options))``, the OCP without its NLPs.
    slots : int
        Worker processes (>= 1).
    start_timeout : float or None
        Seconds one start may run before its worker is killed (None: no limit, and no limit
        on a worker's build either, else `BUILD_ALLOWANCE`).
    """

    def __init__(self, problem: bytes, slots: int, start_timeout: float | None) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="ocpkit-multistart-")
        self.folder = Path(self._tmp.name)
        self._problem, self._timeout = problem, start_timeout
        self._indices: list[int] = []
        self._respawns = 0
        self._slots = [_Slot(k) for k in range(slots)]
        try:
            for slot in self._slots:
                self._spawn(slot)
        except BaseException:
            self.close()
            raise

    def _spawn(self, slot: _Slot) -> None:
        for path in (_current_path(self.folder, slot.number),
                     _ready_path(self.folder, slot.number)):
            path.unlink(missing_ok=True)
        slot.pid, slot.error, slot.killed, slot.spawned = None, None, None, time.time()
        slot.killed_start = None

        if hasattr(os, "fork"):
            # forked here, in the caller's thread, not in the waiting thread: a fork while
            # another thread is inside the dynamic loader (CasADi loading a plugin) gives a
            # child that dies in ld.so
            child = fork_child(_serve, (self._problem, str(self.folder), slot.number))
            slot.pid = child.pid

            def target() -> None:
                try:
                    child.result()
                except BaseException as exc:  # noqa: BLE001 - read by the watching thread
                    slot.error = exc
        else:
            def record(pid: int) -> None:
                slot.pid = pid

            def target() -> None:
                try:
                    run_isolated(_serve, (self._problem, str(self.folder), slot.number),
                                 started=record)
                except BaseException as exc:  # noqa: BLE001 - read by the watching thread
                    slot.error = exc

        slot.thread = threading.Thread(target=target, daemon=True,
                                       name=f"ocpkit-multistart-{slot.number}")
        slot.thread.start()

    def publish(self, starts: list[tuple[int, Any]]) -> None:
        """Hand the workers the starts, ``(index, guess)`` pairs; they claim them in order."""
        self._indices = [index for index, _ in starts]
        _write(self.folder / _STARTS, pack(list(starts)))

    def wait(self, report: Callable[[Outcome], None] | None = None) -> dict[int, Outcome]:
        """Watch the workers until every start has an outcome; the outcomes by start index.

        `report` is called once with each outcome as it is recorded.
        """
        seen: set[int] = set()
        while len(seen) < len(self._indices):  # then the workers left have nothing to do
            busy = False
            for slot in self._slots:
                if slot.finished:
                    continue
                assert slot.thread is not None  # spawned at construction
                if slot.thread.is_alive():
                    self._watch(slot)
                else:
                    self._after_exit(slot)
                busy = busy or not slot.finished
            self._report(seen, report)
            if not busy:
                break
            time.sleep(_POLL)
        outcomes = self._collect()
        fatal = next((s.fatal for s in self._slots if s.fatal is not None),
                     ("crashed", "no worker claimed this start"))
        for index in self._indices:
            if index not in outcomes:
                outcomes[index] = Outcome(index, *fatal)
                if report is not None:
                    report(outcomes[index])
        return outcomes

    def _watch(self, slot: _Slot) -> None:
        """Kill the slot's child when its start (or its build) runs past its time limit."""
        if self._timeout is None or slot.killed is not None or slot.pid is None:
            return
        if not _ready_path(self.folder, slot.number).exists():
            if time.time() - slot.spawned > BUILD_ALLOWANCE:
                slot.killed = f"worker not built within {BUILD_ALLOWANCE:g} s; worker killed"
                _kill(slot.pid)
            return
        current = _read_current(self.folder, slot.number)
        if current is None:
            return
        index, began, _ = current
        if time.time() - began > self._timeout and not _outcome_path(self.folder, index).exists():
            slot.killed = f"start ran past its time limit of {self._timeout:g} s; worker killed"
            slot.killed_start = index
            _kill(slot.pid)

    def _after_exit(self, slot: _Slot) -> None:
        """The slot's child has exited: record what it left, and replace it if it must."""
        error = slot.error
        current = _read_current(self.folder, slot.number)
        culprit = None
        if current is not None and not _outcome_path(self.folder, current[0]).exists():
            culprit = current[0]
        if culprit is None and error is None:
            slot.finished = True  # the queue ran dry
            return
        if culprit is None and current is None:
            # It failed (or was killed) before its first claim: a new one would too.
            kind = "error" if isinstance(error, WorkerError) else "crashed"
            if slot.killed is not None:
                kind = "timeout"
            slot.fatal = (kind, f"worker failed before its first start: {slot.killed or error}")
            slot.finished = True
            return
        if culprit is not None:
            if slot.killed is not None and slot.killed_start not in (None, culprit):
                # the start it was killed for finished as the kill came: this one is collateral
                kind = "crashed"
                reason = (f"worker killed for start {slot.killed_start} past its time limit, "
                          f"which finished as the kill came")
            elif slot.killed is not None:
                kind, reason = "timeout", slot.killed
            elif isinstance(error, WorkerError):
                kind, reason = "error", str(error)
            else:
                kind = "crashed"
                reason = str(error) if error is not None else "worker exited during the start"
            outcome = Outcome(culprit, kind, reason, slot=slot.number)
            _write(_outcome_path(self.folder, culprit), pickle.dumps(outcome))
        self._respawns += 1
        if self._respawns > len(self._indices) + len(self._slots):  # cannot happen: a bound
            slot.fatal = ("crashed", f"workers kept dying: {error}")
            slot.finished = True
            return
        self._spawn(slot)

    def _collect(self) -> dict[int, Outcome]:
        outcomes: dict[int, Outcome] = {}
        for path in self.folder.glob("*.outcome"):
            o = pickle.loads(path.read_bytes())
            outcomes[o.index] = o
        return outcomes

    def _report(self, seen: set[int], report: Callable[[Outcome], None] | None) -> None:
        """Add the starts recorded since the last call to `seen`, and `report` them."""
        for path in self.folder.glob("*.outcome"):
            index = int(path.stem)
            if index not in seen:
                seen.add(index)
                if report is not None:
                    report(pickle.loads(path.read_bytes()))

    def close(self) -> None:
        """End every worker still running and remove the shared folder."""
        _write(self.folder / _STOP, b"")
        while True:
            alive = [s for s in self._slots if s.thread is not None and s.thread.is_alive()]
            if not alive:
                break
            for slot in alive:
                if slot.pid is not None:
                    _kill(slot.pid)
                slot.thread.join(_POLL)  # type: ignore[union-attr]
        self._tmp.cleanup()

    def __enter__(self) -> WorkQueue:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
