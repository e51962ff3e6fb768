"""The stage structure of a stage-wise NLP: how many states, controls and constraint rows
each stage has, as Riccati-based QP solvers (HPIPM) take it.

A stage-wise NLP (`NLPBuilder` with the stages of a stage-wise transcription) is laid out
as ``w = [x_0, u_0, x_1, u_1, ..., x_N, u_N]`` and ``g = [gap_0, con_0, gap_1, con_1, ...,
con_N]``, where ``gap_k`` (``nx[k+1]`` rows) closes the interval, ``x_{k+1} - F(x_k, u_k)``
with a diagonal on ``x_{k+1}``, and ``con_k`` (``ng[k]`` rows) holds stage ``k``'s other
rows, which depend on ``x_k`` and ``u_k`` only. The "states" of a stage are its variables
that the previous stage's gap rows close (the node states, a free final time, the
carried copies of globals); its "controls" are the rest (controls, collocation states,
algebraic states). `stage_structure` checks the layout on the Jacobian's sparsity and
raises `OCPDefinitionError` naming the first row that does not fit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError

__all__ = ["StageStructure", "stage_structure", "structure_of"]


@dataclass(frozen=True)
class StageStructure:
    """The sizes of each stage of a stage-wise NLP.

    Attributes
    ----------
    N : int
        The number of intervals (stages ``0..N``).
    nx, nu, ng : tuple of int, each of length N+1
        States, controls and non-gap constraint rows of each stage; ``nu[N] == 0`` for the
        transcriptions ocpkit ships (the last node has no control of its own).
    """

    N: int
    nx: tuple[int, ...]
    nu: tuple[int, ...]
    ng: tuple[int, ...]

    def qp_options(self) -> dict[str, Any]:
        """The structure as the options of CasADi's ``hpipm`` QP solver (``N``, ``nx``,
        ``nu``, ``ng``; each a list of N+1 numbers).
        """
        return {"N": self.N, "nx": list(self.nx), "nu": list(self.nu), "ng": list(self.ng)}


def stage_structure(nlp: Any) -> StageStructure:
    """The stage structure of a built stage-wise NLP.

    Parameters
    ----------
    nlp : NLP
        Built with a stage-wise solver (``Solver.stagewise``): it carries the stage of every
        variable and constraint row (`NLP.stages`).

    Returns
    -------
    StageStructure

    Raises
    ------
    OCPDefinitionError
        For an NLP that is not stage-wise, or whose rows do not fit the layout of the
        module docstring.
    """
    tags = getattr(nlp, "stages", None)
    if tags is None:
        raise OCPDefinitionError("`nlp` is not stage-wise: build it with a stage-wise solver "
                                 "(Solver.stagewise)")
    if isinstance(tags, StageStructure):
        return tags
    var_stage, is_state, row_stage = tags
    return structure_of(nlp.w, nlp.g, var_stage, is_state, row_stage,
                        getattr(nlp.maps, "row_labels", None))


def structure_of(w: ca.SX | ca.MX, g: ca.SX | ca.MX, var_stage: np.ndarray,
                 is_state: np.ndarray, row_stage: np.ndarray,
                 row_labels: list[str] | None = None) -> StageStructure:
    """The stage structure of the NLP ``(w, g)`` from the stage of each variable and row.

    Parameters
    ----------
    w : casadi.SX or casadi.MX, shape (nw, 1)
        The decision variables, in stage order.
    g : casadi.SX or casadi.MX, shape (ng, 1)
        The constraint rows, in stage order.
    var_stage : ndarray of int, shape (nw,)
        The stage of each variable (non-decreasing).
    is_state : ndarray of bool, shape (nw,)
        Whether each variable is state-like (comes before the stage's controls).
    row_stage : ndarray of int, shape (ng,)
        The stage of each row (non-decreasing).
    row_labels : list of str, optional
        The rows' names, for messages.

    Returns
    -------
    StageStructure

    Raises
    ------
    OCPDefinitionError
        For a layout that does not fit (see the module docstring), naming the row.
    """
    var_stage = np.asarray(var_stage, int)
    row_stage = np.asarray(row_stage, int)
    is_state = np.asarray(is_state, bool)
    N = int(var_stage.max()) if var_stage.size else 0
    if np.any(np.diff(var_stage) < 0) or np.any(np.diff(row_stage) < 0):
        raise OCPDefinitionError("the NLP is not laid out stage by stage")
    if row_stage.size and (row_stage.min() < 0 or row_stage.max() > N):
        raise OCPDefinitionError("a constraint row belongs to no stage of the variables")
    start = np.searchsorted(var_stage, np.arange(N + 2))  # first column of each stage
    nx = [int(np.sum(is_state[start[k]:start[k + 1]])) for k in range(N + 1)]
    for k in range(N + 1):
        block = is_state[start[k]:start[k + 1]]
        if block.size and np.any(block[nx[k]:]):
            raise OCPDefinitionError(f"stage {k}: a state-like variable after a control")
    nu = [int(start[k + 1] - start[k]) - nx[k] for k in range(N + 1)]
    sp = ca.jacobian_sparsity(g, w) if g.numel() else ca.Sparsity(0, int(w.numel()))
    rows, cols = (np.asarray(a, int) for a in sp.get_triplet())
    labels = row_labels or [f"row {i}" for i in range(int(g.numel()))]
    col_stage = var_stage[cols]
    own = row_stage[rows]
    # a row touches its own stage and, for the gap rows, the next stage's states
    bad = (col_stage != own) & (col_stage != own + 1)
    if np.any(bad):
        r = int(rows[np.argmax(bad)])
        raise OCPDefinitionError(f"constraint {labels[r]!r} couples stage {row_stage[r]} with a "
                                 "stage other than the next one")
    nxt = col_stage == own + 1
    gap_rows = np.zeros(int(g.numel()), bool)
    gap_rows[rows[nxt]] = True
    ng = []
    for k in range(N + 1):
        mine = np.flatnonzero(row_stage == k)
        n_gap = int(np.sum(gap_rows[mine]))
        want = nx[k + 1] if k < N else 0
        if n_gap != want or not np.all(gap_rows[mine[:n_gap]]):
            late = mine[n_gap:][gap_rows[mine[n_gap:]]]  # closing rows after another row
            where = f" (at {labels[int(late[0])]!r})" if late.size else ""
            raise OCPDefinitionError(
                f"stage {k}: {n_gap} rows close its interval for {want} states of stage "
                f"{k + 1}, or they do not come first{where}: a Riccati QP needs "
                "x_{k+1} - F(x_k, u_k) = 0 first in each stage")
        if k < N and n_gap:
            sel = nxt & np.isin(rows, mine[:n_gap])
            local_r = rows[sel] - mine[0]
            local_c = cols[sel] - start[k + 1]
            if not (sel.sum() == n_gap and np.array_equal(np.sort(local_r), np.arange(n_gap))
                    and np.array_equal(local_r, local_c)):
                raise OCPDefinitionError(
                    f"stage {k}: its closing rows do not depend on the next stage's states "
                    "one to one (a diagonal on x_{k+1}): controls of the next node in the "
                    "interval (a shaped control, say) do not fit")
        ng.append(int(mine.size) - n_gap)
    return StageStructure(N=N, nx=tuple(nx), nu=tuple(nu), ng=tuple(ng))
