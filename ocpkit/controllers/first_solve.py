"""The first plan of an `MPC` by a multi-start search (``first_solve="multistart"``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from .._validation import check_int

if TYPE_CHECKING:
    from ..ocp.solvers.base import Solver

__all__ = ["FIRST_SOLVES", "check_first_solve", "first_search"]

FIRST_SOLVES = ("cold", "multistart")


def check_first_solve(first_solve: str, starts: int) -> None:
    """Raise ValueError for an unknown `first_solve` or `starts` < 1."""
    if first_solve not in FIRST_SOLVES:
        raise ValueError(f"`first_solve` must be one of {FIRST_SOLVES}, got {first_solve!r}")
    check_int(starts, "starts")


def first_search(ocp: Any, transcription: Any, solver: str | Solver,
                 solver_options: Mapping[str, Any] | None,
                 guess: Any, first_solve: str, starts: int) -> Any:
    """Search `ocp`, as stated (its own initial state), from `starts` starts.

    Returns
    -------
    MultiStart or None
        None for ``first_solve="cold"`` (the first re-plan starts from `guess` or the
        straight line).

    Raises
    ------
    ValueError
        An unknown `first_solve`, `starts` < 1.
    """
    check_first_solve(first_solve, starts)
    if first_solve == "cold":
        return None
    from ..ocp.multistart import multistart

    return multistart(ocp, transcription, starts, solver=solver, solver_options=solver_options,
                      guess=guess, progress=False)
