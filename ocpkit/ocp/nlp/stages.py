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
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ...errors import OCPDefinitionError

__all__ = ["StageStructure", "stage_structure", "try_stage_structure", "with_stage_structure"]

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
