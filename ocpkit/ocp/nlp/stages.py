"""The stage structure of a stage-wise NLP: the states, controls and constraints of each stage.

Structure-exploiting solvers (fatrop, an SQP method with a Riccati-based QP solver) see an
optimal control problem as ``N + 1`` stages. Stage ``k`` owns ``nx[k]`` states followed by
``nu[k]`` controls (every variable that is not a state: controls, collocation and algebraic
states, spline coefficients), and its constraint rows start with the ``nx[k+1]`` gap-closing
rows ``x_{k+1} - F(x_k, u_k) = 0`` followed by its ``ng[k]`` other rows (initial, path,
collocation, terminal). `NLPBuilder` already lays the NLP out in this order (the variables and
rows of each stage together, sorted by priority), so the structure is read off its blocks
(`stage_structure`) instead of being detected from the constraint Jacobian's sparsity.

A state is any variable block with a priority below a control's: the node states, a free final
time carried as a state (``T_{k+1} = T_k``), design variables and carried copies (initial
state, integrals) with their continuity rows. The gap-closing rows of stage ``k`` are its rows
of dynamics priority; there must be exactly as many as the next stage has states.

A Riccati-based QP solver (HPIPM) needs more than the sizes: each row may touch its own stage
and, for the gap rows only, the next stage's states one to one (a diagonal on ``x_{k+1}``).
`structure_of` checks that on the constraint Jacobian's sparsity and names the first row that
does not fit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError

__all__ = ["StageStructure", "stage_structure", "try_stage_structure", "with_stage_structure",
           "structure_of", "stage_tags"]

# The builder's priorities (`ocpkit.ocp.nlp.builder`): below PRIO_CONTROL a variable block is
# a state; rows of priority PRIO_DYNAMICS close the gap to the next stage.
_PRIO_CONTROL = 2
_PRIO_DYNAMICS = 0


@dataclass(frozen=True)
class StageStructure:
    """Sizes of the ``N + 1`` stages of a stage-wise NLP, as fatrop and HPIPM count them.

    Attributes
    ----------
    N : int
        The number of intervals; every tuple has ``N + 1`` entries.
    nx : tuple of int, length N+1
        States of each stage (the first ``nx[k]`` variables of stage ``k``).
    nu : tuple of int, length N+1
        Controls of each stage (its other variables); ``nu[N]`` is 0 unless the last node
        has variables that are not states.
    ng : tuple of int, length N+1
        Constraint rows of each stage besides the ``nx[k+1]`` gap-closing rows that open it.
    """

    N: int
    nx: tuple[int, ...]
    nu: tuple[int, ...]
    ng: tuple[int, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.N, int) or self.N < 0:
            raise OCPDefinitionError(f"`N` must be an int >= 0, got {self.N!r}")
        for name in ("nx", "nu", "ng"):
            value = tuple(int(v) for v in getattr(self, name))
            if len(value) != self.N + 1:
                raise OCPDefinitionError(f"`{name}` must have N+1 = {self.N + 1} entries, "
                                         f"got {len(value)}")
            if min(value) < 0:
                raise OCPDefinitionError(f"`{name}` must be >= 0 everywhere, got {min(value)}")
            object.__setattr__(self, name, value)

    @property
    def n_variables(self) -> int:
        """All variables, ``sum(nx) + sum(nu)``."""
        return sum(self.nx) + sum(self.nu)

    @property
    def n_constraints(self) -> int:
        """All constraint rows, ``sum(nx[1:]) + sum(ng)``."""
        return sum(self.nx[1:]) + sum(self.ng)

    def options(self) -> dict[str, Any]:
        """The structure as ``nlpsol`` options of CasADi's fatrop interface
        (``structure_detection = "manual"`` with ``N``, ``nx``, ``nu``, ``ng``).
        """
        return {"structure_detection": "manual", "N": self.N, "nx": list(self.nx),
                "nu": list(self.nu), "ng": list(self.ng)}

    def qp_options(self) -> dict[str, Any]:
        """The structure as the options of CasADi's ``hpipm`` QP solver (``N``, ``nx``,
        ``nu``, ``ng``; each a list of N+1 numbers).
        """
        return {"N": self.N, "nx": list(self.nx), "nu": list(self.nu), "ng": list(self.ng)}


def _size(block: Any) -> int:
    expr = block.sym if hasattr(block, "sym") else block.expr
    return int(expr.numel())


def stage_structure(blocks: Sequence[Any], cblocks: Sequence[Any]) -> StageStructure:
    """The stage structure of an NLP laid out stage by stage.

    Parameters
    ----------
    blocks : sequence of VarBlock
        The variable blocks in layout order (`NLPBuilder.stage_ordered`): each has ``sym``,
        ``stage`` and ``prio``.
    cblocks : sequence of ConBlock
        The constraint blocks in layout order: each has ``expr``, ``stage`` and ``prio``.

    Returns
    -------
    StageStructure
        With ``N`` the last stage of any block.

    Raises
    ------
    OCPDefinitionError
        If the layout is not stage-wise in fatrop's sense: blocks out of stage order, a
        stage without variables, a state after a control inside a stage, gap-closing rows
        after other rows of their stage, or a number of gap-closing rows that differs from
        the next stage's states.
    """
    if not blocks:
        raise OCPDefinitionError("`blocks` must hold at least one variable block, got none")
    N = max(max(b.stage for b in blocks), max((c.stage for c in cblocks), default=0))
    nx, nu, ng, ndyn = [0] * (N + 1), [0] * (N + 1), [0] * (N + 1), [0] * (N + 1)
    last = (-1, -1)
    for b in blocks:
        state = b.prio < _PRIO_CONTROL
        order = (b.stage, 0 if state else 1)
        if order < last:
            raise OCPDefinitionError(
                f"`blocks` must be in stage order with the states first in each stage; a "
                f"{'state' if state else 'control'} block of stage {b.stage} comes after "
                f"stage {last[0]}'s {'controls' if last[1] else 'states'}")
        last = order
        if state:
            nx[b.stage] += _size(b)
        else:
            nu[b.stage] += _size(b)
    last = (-1, -1)
    for c in cblocks:
        gap = c.prio == _PRIO_DYNAMICS and c.stage < N
        order = (c.stage, 0 if gap else 1)
        if order < last:
            raise OCPDefinitionError(
                f"`cblocks` must be in stage order with the gap-closing rows first in each "
                f"stage; rows of stage {c.stage} come after stage {last[0]}'s")
        last = order
        if gap:
            ndyn[c.stage] += _size(c)
        else:
            ng[c.stage] += _size(c)
    empty = [k for k in range(N + 1) if nx[k] + nu[k] == 0]
    if empty:
        raise OCPDefinitionError(f"every stage must have variables; stage {empty[0]} has none")
    for k in range(N):
        if ndyn[k] != nx[k + 1]:
            raise OCPDefinitionError(
                f"stage {k} must have as many gap-closing rows as stage {k + 1} has states: "
                f"expected {nx[k + 1]}, got {ndyn[k]}")
    return StageStructure(N=N, nx=tuple(nx), nu=tuple(nu), ng=tuple(ng))


def try_stage_structure(blocks: Sequence[Any], cblocks: Sequence[Any]) -> StageStructure | None:
    """`stage_structure` of the layout, or None where it is not stage-wise."""
    try:
        return stage_structure(blocks, cblocks)
    except OCPDefinitionError:
        return None


def with_stage_structure(options: Mapping[str, Any],
                         structure: StageStructure | None) -> dict[str, Any]:
    """`options` with the stage structure filled in where they ask for it.

    Parameters
    ----------
    options : mapping
        Merged ``nlpsol`` options. Only ``structure_detection = "manual"`` without ``N``
        is completed; anything else (the user's own structure, ``"auto"``) is kept.
    structure : StageStructure or None
        The layout's structure (`try_stage_structure`); None: not known (an NLP assembled
        elsewhere) or not stage-wise.

    Returns
    -------
    dict
        A new dict: `structure`'s `StageStructure.options` added, or
        ``structure_detection = "auto"`` (CasADi detects it from the Jacobian) without one.
    """
    out = dict(options)
    if out.get("structure_detection") != "manual" or "N" in out:
        return out
    if structure is None:
        out["structure_detection"] = "auto"
    else:
        out.update(structure.options())
    return out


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


def stage_tags(blocks: Sequence[Any],
               cblocks: Sequence[Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(var_stage, is_state, row_stage)`` of a layout, for `structure_of`: the stage of each
    variable, whether it is state-like (a block of priority below a control's: closed by the
    previous stage's gap rows) and the stage of each constraint row.
    """
    var_stage = [np.full(_size(b), b.stage) for b in blocks]
    is_state = [np.full(_size(b), b.prio < _PRIO_CONTROL) for b in blocks]
    row_stage = [np.full(_size(c), c.stage) for c in cblocks]

    def cat(a: list, dtype: type) -> np.ndarray:
        return np.concatenate(a).astype(dtype) if a else np.zeros(0, dtype)

    return cat(var_stage, int), cat(is_state, bool), cat(row_stage, int)
