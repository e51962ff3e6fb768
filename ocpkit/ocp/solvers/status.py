"""A named reason for a solver's catch-all status, read from the iterate it stopped at.

fatrop reports every failure short of an evaluation error as ``SOLVER_RET_UNKNOWN``
(CasADi's unified status for its return code): an iteration limit, a failed restoration
and a stalled line search all read the same. `named_status` replaces it by what the
returned point shows:

- ``Maximum_Iterations_Exceeded``: the iteration count reached ``max_iter`` (a limit);
- ``Infeasible_Point``: constraints are violated beyond the tolerance at the returned point
  (the solver stopped where the problem is locally infeasible, or could not restore
  feasibility);
- ``Numerical_Difficulties``: feasible, but not optimal to the tolerance (the steps
  stalled).

A NaN or inf iterate is named before this (``Invalid_Number_Detected``, by the solve's
diagnostics). Other statuses are returned unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["UNKNOWN_STATUSES", "named_status"]

#: The catch-all statuses that `named_status` replaces.
UNKNOWN_STATUSES = frozenset({"SOLVER_RET_UNKNOWN", "unknown"})


def _max_iter(options: Mapping[str, Any], plugin: str) -> int | None:
    inner = options.get(plugin)
    value = inner.get("max_iter") if isinstance(inner, Mapping) else None
    if value is None:
        value = options.get("max_iter")
    return int(value) if isinstance(value, int) else None


def named_status(status: str, plugin: str, options: Mapping[str, Any], iterations: int,
                 max_violation: float, tol: float = 1e-6) -> str:
    """`status`, or for a catch-all one the reason the returned iterate shows.

    Parameters
    ----------
    status : str
        The solver's status word.
    plugin : str
        The ``nlpsol`` plugin (where its ``max_iter`` option lives).
    options : mapping
        The options the solver was built with.
    iterations : int
        The iterations it made.
    max_violation : float
        The largest constraint violation at the returned point.
    tol : float
        The feasibility tolerance.

    Returns
    -------
    str
    """
    if status not in UNKNOWN_STATUSES:
        return status
    limit = _max_iter(options, plugin)
    if limit is not None and iterations >= limit:
        return "Maximum_Iterations_Exceeded"
    if max_violation > tol:
        return "Infeasible_Point"
    return "Numerical_Difficulties"
