"""The result file of a study: JSON lines, appended one finished case at a time.

Each line is one case record with its ``key`` (a stable hash of the case spec). A record
is flushed as soon as its case finishes, so a study that is killed loses only the cases
that were running; re-running the study reads the file and skips the keys it holds. When
a key appears twice (a failed case retried) the last record wins.

A line cut short by a kill, or a record that is not an object with a string ``key``, is
skipped on reading with a `StoreWarning` naming its line; `ResultStore.repair` (run by
`Study.run` before it writes) moves such lines aside, to ``<file>.rejected``. A study
holds an advisory lock (``fcntl.flock`` on ``<file>.lock``) while it runs, so a second
study on the same file waits for the first, then finds its cases done. A folder that cannot
be written or read (read-only, a full disk) raises `ocpkit.errors.StoreError`, one line
naming the folder; what the file holds is kept.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
import warnings
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, TextIO

from ..errors import StoreError
from .record_check import record_problem

__all__ = ["ResultStore", "StoreWarning", "to_jsonable", "atomic_write"]


class StoreWarning(UserWarning):
    """A line of a result file that is not a record (cut short, or malformed) was skipped."""

RESULTS_NAME = "results.jsonl"


@contextlib.contextmanager
def _system_errors(path: Path, doing: str) -> Iterator[None]:
    """Turn an `OSError` of the block (a read-only folder, a full disk) into one
    `StoreError` line naming the folder of `path`; a `StoreError` passes as it is.
    """
    try:
        yield
    except StoreError:
        raise
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        folder = str(path.parent)
        raise StoreError(
            f"cannot {doing} the results in {folder}: {reason} (the finished cases are "
            f"kept in {path}; free space or fix the folder's permissions, then run the "
            "same study again to resume)", exc.errno, folder) from None


def to_jsonable(value: Any) -> Any:
    """`value` with numpy scalars and arrays made plain, and non-finite floats made None."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return to_jsonable(value.tolist())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return str(value)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], newline: str | None = None) -> Iterator[TextIO]:
    """Open a temporary file beside `path` for writing text; rename it over `path` when the
    block ends without an error. Readers (and a concurrent writer) see the old file or the
    new one, never a mix.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


class ResultStore:
    """A JSON-lines file of case records.

    Parameters
    ----------
    path : str or Path
        The file, or a folder (the file is then ``<folder>/results.jsonl``). Parent
        folders are created on the first write.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        path = Path(path)
        if path.suffix != ".jsonl":
            path = path / RESULTS_NAME
        self.path = path

    def _scan(self) -> tuple[dict[str, dict[str, Any]], list[tuple[int, str, str]]]:
        """Records by key and the rejected lines ``(line number, text, why)``."""
        with _system_errors(self.path, "read"):
            return self._scan_file()

    def _scan_file(self) -> tuple[dict[str, dict[str, Any]], list[tuple[int, str, str]]]:
        out: dict[str, dict[str, Any]] = {}
        bad: list[tuple[int, str, str]] = []
        if not self.path.exists():
            return out, bad
        with open(self.path, encoding="utf-8", errors="replace") as fh:
            for number, raw in enumerate(fh, start=1):
                line = raw.strip()
                if not line:
                    continue
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:
                    bad.append((number, line, "not a whole JSON line (cut short by a kill?)"))
                    continue
                if not isinstance(record, dict) or not isinstance(record.get("key"), str):
                    bad.append((number, line, "not a record: an object with a string 'key'"))
                    continue
                why = record_problem(record)
                if why is not None:  # parses, but the report could not use it
                    bad.append((number, line, f"not a usable record: {why}"))
                    continue
                out.pop(record["key"], None)
                out[record["key"]] = record
        return out, bad

    def load(self) -> dict[str, dict[str, Any]]:
        """Records by key, in file order (the last record of a key wins).

        Lines that are not records are skipped, each with a `StoreWarning`.
        """
        out, bad = self._scan()
        for number, line, why in bad:
            shown = line if len(line) <= 60 else line[:57] + "..."
            warnings.warn(f"{self.path}, line {number}: skipped, {why}: {shown}",
                          StoreWarning, stacklevel=2)
        return out

    def repair(self) -> int:
        """Move the lines that are not records to ``<file>.rejected``; return how many.

        The file is rewritten atomically (a temporary file renamed over it), so a kill
        during the repair leaves the old file or the new one. Call it with the lock held.
        """
        _, bad = self._scan()
        if not bad:
            return 0
        rejected = self.path.with_name(self.path.name + ".rejected")
        with _system_errors(self.path, "write"):
            self._move_aside(bad, rejected)
        warnings.warn(f"{self.path}: {len(bad)} line(s) that were not records moved to "
                      f"{rejected}", StoreWarning, stacklevel=2)
        return len(bad)

    def _move_aside(self, bad: list[tuple[int, str, str]], rejected: Path) -> None:
        drop = {number for number, _, _ in bad}
        with open(rejected, "a", encoding="utf-8") as fh:
            for number, line, why in bad:
                fh.write(json.dumps({"line": number, "why": why, "text": line}) + "\n")
        with open(self.path, encoding="utf-8", errors="replace") as src:
            keep = [raw if raw.endswith("\n") else raw + "\n"
                    for number, raw in enumerate(src, start=1)
                    if number not in drop and raw.strip()]
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=self.path.name, suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.writelines(keep)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    @contextlib.contextmanager
    def locked(self, progress: TextIO | None = None) -> Iterator["ResultStore"]:
        """Hold the file's advisory lock (``<file>.lock``): one study writes at a time.

        If another process holds it, a line saying so goes to `progress` and this waits.
        """
        import fcntl

        lock_path = self.path.with_name(self.path.name + ".lock")
        with _system_errors(self.path, "write"):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fh = open(lock_path, "a+")  # noqa: SIM115 - closed by the `with fh` below
        with fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read().strip() or "another process"
                if progress is not None:
                    print(f"{self.path} is in use by another study ({holder}); waiting for it "
                          "to finish", file=progress, flush=True)
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            try:
                with _system_errors(self.path, "write"):
                    fh.seek(0)
                    fh.truncate()
                    fh.write(f"pid {os.getpid()}\n")
                    fh.flush()
                yield self
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

    def records(self) -> list[dict[str, Any]]:
        """All records, one per key."""
        return list(self.load().values())

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record as a line and flush it to the operating system.

        Raises
        ------
        StoreError
            The folder is read-only or the disk full (one line naming the folder).
        """
        if "key" not in record:
            raise ValueError("`record` must have a 'key'")
        line = json.dumps(to_jsonable(record), sort_keys=False, allow_nan=False)
        with _system_errors(self.path, "write"):
            self._append_line(line)

    def _append_line(self, line: str) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a+b") as fh:
            # A previous run killed mid-line left no newline: start a fresh line.
            fh.seek(0, os.SEEK_END)
            if fh.tell() > 0:
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":
                    fh.write(b"\n")
            fh.write(line.encode("utf-8") + b"\n")
            fh.flush()

    def extend(self, records: Iterable[Mapping[str, Any]]) -> None:
        """Append several records."""
        for record in records:
            self.append(record)

    def __repr__(self) -> str:
        return f"ResultStore({str(self.path)!r})"
