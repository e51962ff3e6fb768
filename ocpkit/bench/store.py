"""The result file of a study: JSON lines, appended one finished case at a time.

Each line is one case record with its ``key`` (a stable hash of the case spec). A record
is flushed as soon as its case finishes, so a study that is killed loses only the cases
that were running; re-running the study reads the file and skips the keys it holds. A line
cut short by a kill is ignored on reading (and the next record starts on a new line). When
a key appears twice (a failed case retried) the last record wins.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["ResultStore", "to_jsonable"]

RESULTS_NAME = "results.jsonl"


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

    def load(self) -> dict[str, dict[str, Any]]:
        """Records by key, in file order (the last record of a key wins)."""
        out: dict[str, dict[str, Any]] = {}
        if not self.path.exists():
            return out
        with open(self.path, encoding="utf-8") as fh:
            for line in fh:
                line = line.strip()
                if not line:
                    continue
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut short when the study was killed
                if isinstance(record, dict) and "key" in record:
                    out.pop(record["key"], None)
                    out[record["key"]] = record
        return out

    def records(self) -> list[dict[str, Any]]:
        """All records, one per key."""
        return list(self.load().values())

    def append(self, record: Mapping[str, Any]) -> None:
        """Write one record as a line and flush it to the operating system."""
        if "key" not in record:
            raise ValueError("`record` must have a 'key'")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps(to_jsonable(record), sort_keys=False, allow_nan=False)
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
