"""Whether a line of a results file is a record the study and its report can use.

A line that parses and has a string ``key`` but garbage fields (``"success": "yes"``, an
``objective`` that is a list) used to count as a finished case, and the report then failed
on it. `record_problem` names the first field of the wrong type; the store rejects such a
line as it rejects a torn one (kept aside, the case run again).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["record_problem"]

_STRINGS = ("status",)
_OPTIONAL_STRINGS = ("problem", "method", "solver", "solver_status", "reason", "reference_label",
                     "reference_kind",
                     "reference_source", "resim_error", "host")
_NUMBERS = ("objective", "reference_objective", "objective_error", "objective_rel_error",
            "tf", "reference_tf", "tf_error", "objective_spread", "max_violation",
            "define_time", "build_time", "solve_time", "solve_time_min", "solve_time_max",
            "solve_time_iqr", "resim_defect", "peak_rss_mb", "worker_time")
_INTEGERS = ("N", "final_N", "mesh_rounds", "repeats", "iterations", "n_variables",
             "n_constraints", "nnz_jacobian", "nnz_hessian", "pid")
_LISTS = ("solve_times", "wall_times")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def record_problem(record: Mapping[str, Any]) -> str | None:
    """Why `record` is not a usable result record (the first bad field), or None."""
    if "success" in record and not isinstance(record["success"], bool):
        return f"field 'success' must be true or false, got {record['success']!r}"
    for name in _STRINGS:
        if name in record and not isinstance(record[name], str):
            return f"field {name!r} must be a string, got {record[name]!r}"
    for name in _OPTIONAL_STRINGS:
        if record.get(name) is not None and not isinstance(record[name], str):
            return f"field {name!r} must be a string or null, got {record[name]!r}"
    for name in _NUMBERS:
        if record.get(name) is not None and not _is_number(record[name]):
            return f"field {name!r} must be a number or null, got {record[name]!r}"
    for name in _INTEGERS:
        v = record.get(name)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            return f"field {name!r} must be an integer >= 0 or null, got {v!r}"
    v = record.get("transcription")
    if v is not None and not isinstance(v, (str, dict)):
        return f"field 'transcription' must be an object or a string, got {v!r}"
    for name in _LISTS:
        v = record.get(name)
        if v is not None and (not isinstance(v, list) or not all(map(_is_number, v))):
            return f"field {name!r} must be a list of numbers or null, got {v!r}"
    return None
