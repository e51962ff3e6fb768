"""The first plan of an `MPC` by a multi-start search (``first_solve="multistart"``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .._validation import check_int

__all__ = ["FIRST_SOLVES", "first_search"]

FIRST_SOLVES = ("cold", "multistart")


def first_search(ocp: Any, transcription: Any, solver: str, solver_options: Mapping[str, Any] | None,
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
    if first_solve not in FIRST_SOLVES:
        raise ValueError(f"`first_solve` must be one of {FIRST_SOLVES}, got {first_solve!r}")
    starts = check_int(starts, "starts")
    if first_solve == "cold":
        return None
    from ..ocp.multistart import multistart

    return multistart(ocp, transcription, starts, solver=solver, solver_options=solver_options,
                      guess=guess, progress=False)
