"""What runs in a worker process: one case built, solved `repeats` times, and measured.

`run_case` returns a flat, JSON-able record with the fields of `RECORD_FIELDS`. Every
exception it meets becomes data (``status="error"`` with the phase and the message), so only
a crash or a hang of the process itself is left for the harness to record
(`failure_record`).

Status values: ``ok`` (the solver converged), ``not-converged`` (it returned without
success; ``solver_status`` has its word), ``error`` (an exception while building, solving
or measuring), ``timeout`` and ``crashed`` (set by the harness).
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from typing import Any

import numpy as np

from .specs import make_transcription

__all__ = ["RECORD_FIELDS", "run_case", "failure_record", "peak_rss_mb"]

RECORD_FIELDS = (
    # the case
    "key", "problem", "method", "N", "final_N", "mesh_rounds", "transcription", "solver",
    "solver_options", "repeats",
    # outcome
    "success", "status", "solver_status", "reason",
    # accuracy
    "objective", "reference_objective", "reference_label", "reference_kind", "reference_source",
    "objective_error", "objective_rel_error", "tf", "reference_tf", "tf_error",
    "objective_spread", "max_violation",
    # effort
    "iterations", "define_time", "build_time", "solve_time", "solve_time_min",
    "solve_time_max", "solve_time_iqr", "solve_times", "wall_times",
    "n_variables", "n_constraints", "nnz_jacobian", "nnz_hessian",
    # re-simulation and worker
    "resim_defect", "resim", "resim_error", "peak_rss_mb", "worker_time", "host", "pid", "versions",
)
_SIZE_FIELDS = ("n_variables", "n_constraints", "nnz_jacobian", "nnz_hessian")


def peak_rss_mb() -> float | None:
    """Peak resident memory of this process in MiB (None where ``resource`` is missing)."""
    try:
        import resource
    except ImportError:
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # Linux reports KiB, macOS bytes.
    return peak / (1024.0**2) if sys.platform == "darwin" else peak / 1024.0


def _versions() -> dict[str, str]:
    import casadi

    from .. import __version__

    return {"python": platform.python_version(), "casadi": casadi.__version__,
            "ocpkit": __version__}


def _blank(case: Any) -> dict[str, Any]:
    record: dict[str, Any] = dict.fromkeys(RECORD_FIELDS)
    spec = case.spec
    record.update(
        key=case.key, problem=case.problem.name, method=case.method, N=spec["N"],
        transcription=spec, solver=case.solver, solver_options=case.options,
        repeats=case.repeats, success=False,
    )
    return record


def failure_record(case: Any, status: str, reason: str) -> dict[str, Any]:
    """The record of a case that produced no result (crash, timeout, harness error)."""
    record = _blank(case)
    record.update(status=status, reason=reason)
    return record


def _stats_dict(stats: Any) -> dict[str, Any]:
    if stats is None:
        return {}
    if isinstance(stats, Mapping):
        items = dict(stats)
    elif is_dataclass(stats) and not isinstance(stats, type):
        items = asdict(stats)
    else:
        items = {k: v for k, v in vars(stats).items() if not k.startswith("_")}
    return {k: v for k, v in items.items() if isinstance(v, (int, float, str, bool, type(None)))}


def _number(value: Any) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _accuracy(problem: Any, spec: Mapping[str, Any], objective: float | None,
              tf: float | None) -> dict[str, Any]:
    ref = problem.reference_for(spec, objective)
    if ref is None:
        return {"reference_kind": "none"}
    out: dict[str, Any] = {
        "reference_objective": ref.objective,
        "reference_label": ref.label or None,
        "reference_kind": "continuous" if ref.continuous else "discrete",
        "reference_source": ref.source,
        "reference_tf": ref.tf,
    }
    if objective is not None:
        err = abs(objective - ref.objective)
        out["objective_error"] = err
        out["objective_rel_error"] = err / abs(ref.objective) if ref.objective != 0 else None
    if tf is not None and ref.tf is not None:
        out["tf_error"] = abs(tf - ref.tf)
    return out


# The largest state error against the plan at the nodes, under the names it may have.
_DEFECT_KEYS = ("node_error", "resim_defect", "defect", "max_defect", "state_defect", "node_defect")


def _scalar(v: Any) -> bool:
    return isinstance(v, (int, float, str, bool, type(None)))


def _resim_fields(value: Any) -> dict[str, Any]:
    if isinstance(value, Mapping):  # scalars, and maps of them (the final miss by state)
        return {str(k): (dict(v) if isinstance(v, Mapping) else v) for k, v in value.items()
                if _scalar(v) or (isinstance(v, Mapping) and all(map(_scalar, v.values())))}
    return _stats_dict(value) if value is not None and hasattr(value, "__dict__") else {}


def _resimulate(sol: Any, record: dict[str, Any]) -> None:
    """Call ``sol.resimulate()`` where it exists; keep the defect it reports."""
    resim = getattr(sol, "resimulate", None)
    if resim is None:
        return
    try:
        returned = resim()
    except Exception as exc:  # noqa: BLE001 - a failed accuracy check is data, the case stands
        record["resim_error"] = f"{type(exc).__name__}: {exc}"
        return
    stats = getattr(sol, "stats", None)
    fields = _resim_fields(getattr(stats, "resim", None)) or _resim_fields(returned)
    fields.update({k: v for k, v in _stats_dict(stats).items() if k.startswith("resim_")})
    record["resim"] = fields or None
    defect = next((fields[k] for k in _DEFECT_KEYS if k in fields), None)
    if defect is None:
        found = [v for k, v in fields.items() if "defect" in k and _number(v) is not None]
        defect = max(found) if found else None
    record["resim_defect"] = _number(defect)


def run_case(case: Any) -> dict[str, Any]:
    """Build and solve one case `case.repeats` times; return its record.

    The first solve's solution gives the accuracy fields, iterations and NLP sizes; the
    solve time fields are over all repeats (one only when the first solve fails)
    (``stats.solve_time``, the solver's own clock; ``wall_times`` include ocpkit's per-solve
    overhead). ``define_time`` is the time of `Problem.build` (the OCP statement),
    ``build_time`` the transcription's (``stats.build_time`` of the first solve).
    """
    t_start = time.perf_counter()
    record = _blank(case)
    record.update(host=platform.node(), pid=os.getpid())
    phase = "build"
    try:
        record["versions"] = _versions()
        t0 = time.perf_counter()
        ocp = case.problem.build()
        record["define_time"] = time.perf_counter() - t0
        phase = "transcription"
        transcription = make_transcription(case.spec)
        guess = case.problem.initial_guess(case.spec)
        phase = "solve"
        sols, walls = [], []
        refine = case.spec.get("refine")  # `ocpkit bench --refine TOL`: mesh refinement
        extra = {} if refine is None else {"refine": refine}
        for _ in range(case.repeats):
            t0 = time.perf_counter()
            sol = ocp.solve(transcription, solver=case.solver, solver_options=case.options or None,
                            guess=guess, **extra)
            walls.append(time.perf_counter() - t0)
            sols.append(sol)
            if not sols[0].success:
                break  # the time of a failure says little; do not repeat it
        phase = "measure"
        _measure(case, sols, walls, record)
        phase = "resimulate"
        if record["success"]:
            _resimulate(sols[0], record)
    except Exception as exc:  # noqa: BLE001 - every failure of a case is recorded, not raised
        record.update(status="error", success=False, reason=f"{phase}: {type(exc).__name__}: {exc}")
    record["peak_rss_mb"] = peak_rss_mb()
    record["worker_time"] = time.perf_counter() - t_start
    return record


def _failure_reason(sol: Any) -> str:
    status, message = str(sol.status), str(getattr(sol, "message", "") or "")
    return message if status in message else f"{status}: {message}".strip(": ")


def _measure(case: Any, sols: list[Any], walls: list[float], record: dict[str, Any]) -> None:
    first = sols[0]
    stats = _stats_dict(getattr(first, "stats", None))
    success = bool(first.success)
    objective = _number(first.cost)
    tf = _number(first.tf)
    record.update(
        success=success,
        status="ok" if success else "not-converged",
        solver_status=str(first.status),
        reason=None if success else _failure_reason(first),
        objective=objective,
        tf=tf,
        iterations=stats.get("iterations"),
        build_time=_number(stats.get("build_time")),
        max_violation=_number(stats.get("max_violation")),
        **{k: stats.get(k) for k in _SIZE_FIELDS},
    )
    record.update(_accuracy(case.problem, case.spec, objective, tf))
    history = getattr(getattr(first, "stats", None), "mesh_history", None)
    record["final_N"] = int(first.N) if hasattr(first, "N") else None
    if history:  # refined: every round's build and solve (and error estimate) counts
        record["mesh_rounds"] = len(history)
        record["build_time"] = float(sum(h["build_time"] for h in history))
    costs = [_number(s.cost) for s in sols]
    numbers = [c for c in costs if c is not None]
    if len(numbers) == len(costs):
        record["objective_spread"] = max(numbers) - min(numbers)
    times = []
    for s, wall in zip(sols, walls):
        t = _number(_stats_dict(getattr(s, "stats", None)).get("solve_time"))
        rounds = getattr(getattr(s, "stats", None), "mesh_history", None)
        if rounds:
            t = float(sum(h["solve_time"] + h["estimate_time"] for h in rounds))
        times.append(wall if t is None else t)
    arr = np.asarray(times)
    q1, q3 = np.percentile(arr, [25, 75])
    record.update(
        solve_time=float(np.median(arr)),
        solve_time_min=float(arr.min()),
        solve_time_max=float(arr.max()),
        solve_time_iqr=float(q3 - q1),
        solve_times=[float(t) for t in times],
        wall_times=[float(w) for w in walls],
    )
