"""The assembly layer: decision variables and constraint rows in stage order, and the solver call.

Transcriptions declare SX variables and constraints through `NLPBuilder`, tagged with their
stage so that the finished NLP is laid out stage by stage (what structure-exploiting
solvers such as fatrop need), whatever order they were declared in. `NLPBuilder.finish`
returns an `NLP`: the CasADi ``nlpsol`` built once, plus index maps that turn an OCP's
current numbers (bounds, boundary values, guesses) into the solver's inputs, so a re-solve
with new values builds nothing.

Why not ``casadi.Opti``: Opti assembles in MX and adds per-solve overhead (about 15 ms for
P1 against about 5 ms for a direct ``nlpsol`` call); SX assembly here is
expanded by construction, keeps a name for every constraint row, and lays out stages for
fatrop. The vocabulary (variables, ``subject_to``, parameters) is Opti's.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError
from ..solvers.base import Solver, merge_options
from ..solvers.quiet import build_nlpsol
from ..solvers.scaling import solver_problem
from .built import NLP
from .stages import (
    StageStructure,
    stage_tags,
    structure_of,
    try_stage_structure,
    with_stage_structure,
)

__all__ = ["NLPBuilder", "NLP", "VarBlock", "ConBlock"]

# Declaration order inside a stage, as fatrop wants it: variables (states before controls),
# then the gap-closing constraint, then initial, path and terminal constraints.
# A free final time carried stage-wise is a state for fatrop, so it comes with the states.
PRIO_STATE, PRIO_TIME, PRIO_CONTROL, PRIO_AUX = 0, 1, 2, 3  # AUX: collocation states
PRIO_DYNAMICS, PRIO_INITIAL, PRIO_PATH, PRIO_FINAL = 0, 1, 2, 3


@dataclass
class VarBlock:
    """A block of decision variables declared by `NLPBuilder.variable`: its symbol and
    where it goes in the stage-wise ordering.
    """

    sym: ca.SX
    kind: str  # "x" (state-like), "u" (control), "tf" (final time), "v" (design
    # variable), "c" (a carried copy: the initial state or an integral, see `globals`),
    # "z" (algebraic states of a DAE)
    stage: int
    prio: int
    tau: float  # position in the horizon, in [0, 1], for guesses
    label: str  # "state", "control", "final time", ...
    node: int


@dataclass
class ConBlock:
    """A block of constraint rows ``lb <= expr <= ub`` added by `NLPBuilder.constrain`."""

    expr: ca.SX
    lb: np.ndarray
    ub: np.ndarray
    equality: np.ndarray
    stage: int
    prio: int
    labels: list[str]
    source: tuple | None = None  # ("initial" | "final", state indices): values set at solve


class NLPBuilder:
    """Collects variables, constraints and the objective of one NLP.

    Parameters
    ----------
    p : casadi.SX or casadi.MX
        The NLP's parameter vector (the OCP's parameters). An MX vector makes the whole NLP
        MX, for transcriptions that call functions with no SX form (CVODES).
    """

    def __init__(self, p: ca.SX | ca.MX) -> None:
        self.p = p
        self.sym = ca.MX if isinstance(p, ca.MX) else ca.SX
        self.vars: list[VarBlock] = []
        self.cons: list[ConBlock] = []
        self.f = self.sym(0)
        #: Control samples inside the intervals, ``(roots (d,), SX (nu, N*d))``, for
        #: transcriptions whose controls are not piecewise constant.
        self.control_points: tuple | None = None
        #: Carried copies of globals and their values as expressions of the other
        #: variables, ``[(variable, expression)]``: their start values follow the guess.
        self.carried: list[tuple] = []
        #: The control at each node, SX (nu, N+1), for shaped controls (None: the
        #: interval's control, the last interval's at the last node).
        self.node_controls: ca.SX | None = None
        #: The horizon's start time (physical time of node 0): None (0) for a single OCP,
        #: a symbol for a phase of a `Trajectory` (`ocpkit.ocp.phases.trajectory`).
        self.t0: ca.SX | None = None

    def variable(
        self, n: int, kind: str, stage: int, *, tau: float = 0.0, label: str = "",
        node: int = 0, prio: int | None = None,
    ) -> ca.SX:
        """Declare ``n`` decision variables; return their SX symbol, shape (n, 1)."""
        sym = self.sym.sym(f"{kind}{stage}", n)
        if prio is None:
            prio = {"x": PRIO_STATE, "u": PRIO_CONTROL, "tf": PRIO_TIME, "v": PRIO_TIME,
                    "c": PRIO_TIME, "z": PRIO_AUX}[kind]
        self.vars.append(VarBlock(sym, kind, stage, prio, float(tau), label, node))
        return sym

    def constrain(
        self, expr: ca.SX, lb: Any, ub: Any, *, stage: int, prio: int, labels: list[str],
        equality: Any = None, source: tuple | None = None,
    ) -> None:
        """Add rows ``lb <= expr <= ub`` (``labels`` names each row)."""
        n = int(expr.numel())
        if n == 0:
            return
        # np.isscalar narrows to numpy's scalar union (complex and bytes included), which
        # float() refuses at run time as it always did.
        lb = (np.full(n, float(lb)) if np.isscalar(lb)  # type: ignore[arg-type]
              else np.array(lb, dtype=float).reshape(n))
        ub = (np.full(n, float(ub)) if np.isscalar(ub)  # type: ignore[arg-type]
              else np.array(ub, dtype=float).reshape(n))
        if equality is None:
            eq = lb == ub
        elif np.isscalar(equality):
            eq = np.full(n, bool(equality))
        else:
            eq = np.array(equality, dtype=bool).reshape(n)
        if expr.size2() != 1:
            expr = ca.reshape(expr, n, 1)
        self.cons.append(ConBlock(expr, lb, ub, eq, stage, prio, list(labels), source))

    def add_objective(self, expr: ca.SX) -> None:
        """Add the scalar term `expr` to the objective."""
        self.f = self.f + expr

    def stage_ordered(self) -> tuple[list, list]:
        """The variable and constraint blocks in stage order (then priority, then the order
        they were added): the layout of the NLP, whatever the declaration order.
        """
        blocks = sorted(self.vars, key=lambda b: (b.stage, b.prio))
        cblocks = sorted(self.cons, key=lambda c: (c.stage, c.prio))
        return blocks, cblocks

    def finish(
        self, X: ca.SX, U: ca.SX, tf: ca.SX, *, solver: Solver, options: dict, name: str,
        nx: int, nu: int, jit: bool = False,
    ) -> "NLP":
        """Order everything by stage, build the ``nlpsol`` of `solver` (a `Solver`: its
        plugin, equality flags, NaN-safe and scaled cost) and the index maps.
        """
        spec = solver
        blocks, cblocks = self.stage_ordered()
        w = ca.vertcat(*[b.sym for b in blocks])
        g = ca.vertcat(*[c.expr for c in cblocks]) if cblocks else self.sym(0, 1)
        maps = _IndexMaps.from_blocks(blocks, cblocks, nx, nu)
        qp_structure = spec.structure_options if spec.stagewise else None
        stages: StageStructure | None = None
        if qp_structure is not None:  # checked on the sparsity (found once: the layout's)
            stages = structure_of(w, g, *stage_tags(blocks, cblocks), maps.row_labels)
        elif spec.stagewise:
            stages = try_stage_structure(blocks, cblocks)
        opts = with_stage_structure(options, stages)  # fatrop's manual structure
        if spec.equality_flags:
            opts["equality"] = [bool(e) for e in maps.equality]
        if qp_structure is not None and stages is not None:
            opts = merge_options(opts, qp_structure(stages))
        problem, scaling = solver_problem(w, self.f, g, self.p, spec)
        if spec.problem_options is not None:  # sqp_hpipm's convexified Hessian, say
            opts = spec.problem_options(problem, opts)
        try:
            solver = build_nlpsol(name, spec, problem, opts)
        except RuntimeError as exc:
            if spec.structure_options is not None and stages is not None:
                # the QP solver refused the blocks: a Hessian coupling non-adjacent stages, say
                said = str(exc).strip().splitlines()[-1][:300]
                raise OCPDefinitionError(
                    f"{spec.name} cannot take this NLP's stage structure (each stage's cost "
                    f"and rows may couple its own variables only, and the next stage's states "
                    f"through the interval's gap rows): {said}") from None
            if "N" not in opts or "N" in options:  # not the structure ocpkit added
                raise
            # CasADi refuses the structure read off the layout: let it detect one.
            opts = {k: v for k, v in opts.items() if k not in ("N", "nx", "nu", "ng")}
            opts["structure_detection"] = "auto"
            stages = None
            solver = build_nlpsol(name, spec, problem, opts)
        source: dict | str = problem  # the symbolic problem, or a compiled library's path
        if jit:
            from ..._casadi.jit import compiled_source

            library = compiled_source(solver, name)
            if library is not None:
                try:
                    solver, source = build_nlpsol(name, spec, library, opts), library
                except RuntimeError as exc:  # a library without the functions, say
                    warnings.warn(f"jit=True: the compiled library cannot be used "
                                  f"({str(exc).strip().splitlines()[-1][:200]}); using "
                                  "interpreted functions", RuntimeWarning, stacklevel=4)
        outs = [X, U, tf]
        if self.control_points is not None:
            outs.append(self.control_points[1])
        traj = ca.Function(f"{name}_traj", [w, self.p], outs)
        picks = _selection(ca.vertcat(ca.vec(X), ca.vec(U), tf), w) if len(outs) == 3 else None
        carried = None
        if self.carried:
            offsets, at = {}, 0
            for blk in blocks:
                offsets[id(blk.sym)] = at
                at += int(blk.sym.numel())
            idx = np.concatenate([offsets[id(v)] + np.arange(v.numel()) for v, _ in self.carried])
            carried = (idx, ca.Function(f"{name}_carried", [w, self.p],
                                        [ca.vertcat(*[e for _, e in self.carried])]))
        return NLP(solver=solver, traj=traj, maps=maps, w=w, g=g, f=self.f, p=self.p,
                   options=opts, source=source, picks=picks, carried=carried, scaling=scaling,
                   control_roots=None if self.control_points is None else self.control_points[0],
                   stages=stages)


# IPOPT's derivative functions by their names inside a solver, and the options that take them.
def _selection(expr: ca.SX | ca.MX, w: ca.SX | ca.MX) -> np.ndarray | None:
    """Indices ``i`` with ``expr == w[i]`` entry by entry, or None if `expr` is not a selection."""
    if not isinstance(expr, ca.SX) or not expr.is_valid_input():
        return None
    try:  # evaluated at w = (0, 1, 2, ...), a selection returns its own indices
        pick = ca.Function("pick", [w], [expr])
    except RuntimeError:  # symbols that are not variables (free parameters)
        return None
    out = np.asarray(pick(np.arange(w.numel(), dtype=float))).reshape(-1)
    return np.rint(out).astype(int)


@dataclass
class _IndexMaps:
    nw: int
    ng: int
    x_idx: np.ndarray  # (M, nx) indices of state-like blocks
    x_tau: np.ndarray  # (M,)
    u_idx: np.ndarray  # (K, nu)
    u_tau: np.ndarray  # (K,)
    tf_idx: np.ndarray  # (T,)
    v_idx: np.ndarray  # (S, nv): the design variables, one row per carried copy
    z_blocks: list  # (start, n, tau): a DAE's algebraic-state blocks
    var_labels: list[tuple[int, int, str, int, str]]  # (start, n, label, node, kind)
    lbg: np.ndarray
    ubg: np.ndarray
    equality: np.ndarray
    row_labels: list[str]
    sources: list[tuple[str, np.ndarray, np.ndarray]]  # (kind, rows, state indices)

    def bounds(self, x_bounds: tuple, u_bounds: tuple, tf_bounds: tuple,
               initial: dict[int, float], final: dict[int, float],
               v_bounds: tuple | None = None) -> tuple[np.ndarray, ...]:
        """The solver's ``lbx, ubx, lbg, ubg`` from an OCP's current numbers.

        Parameters
        ----------
        x_bounds : (ndarray, ndarray), each shape (nx,)
            Lower and upper bounds of the states.
        u_bounds : (ndarray, ndarray), each shape (nu,)
            Lower and upper bounds of the controls.
        tf_bounds : (float, float)
            Lower and upper bounds of the final time.
        initial, final : dict of state index to value
            The fixed boundary states.
        v_bounds : (ndarray (nv,), ndarray (nv,)), optional
            Bounds of the design variables.
        """
        lbx, ubx = np.full(self.nw, -np.inf), np.full(self.nw, np.inf)
        lbx[self.x_idx], ubx[self.x_idx] = x_bounds
        lbx[self.u_idx], ubx[self.u_idx] = u_bounds
        lbx[self.tf_idx], ubx[self.tf_idx] = tf_bounds
        if self.v_idx.size:
            assert v_bounds is not None  # an NLP with design variables needs their bounds
            lbx[self.v_idx], ubx[self.v_idx] = v_bounds
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        for kind, rows, idx in self.sources:
            if kind == "state_bounds":
                lbg[rows], ubg[rows] = x_bounds[0][idx], x_bounds[1][idx]
                continue
            vals = initial if kind == "initial" else final
            v = np.array([vals[i] for i in idx])
            lbg[rows], ubg[rows] = v, v
        return lbx, ubx, lbg, ubg

    @classmethod
    def from_blocks(cls, blocks: list[VarBlock], cblocks: list[ConBlock], nx: int, nu: int):
        offset = 0
        x_idx, x_tau, u_idx, u_tau, tf_idx, v_idx, labels = [], [], [], [], [], [], []
        z_blocks: list = []
        for b in blocks:
            n = int(b.sym.numel())
            idx = np.arange(offset, offset + n)
            if b.kind == "x":
                x_idx.append(idx)
                x_tau.append(b.tau)
            elif b.kind == "u":
                u_idx.append(idx)
                u_tau.append(b.tau)
            elif b.kind == "tf":
                tf_idx.extend(idx.tolist())
            elif b.kind == "v":
                v_idx.append(idx)
            elif b.kind == "z":
                z_blocks.append((offset, n, b.tau))
            labels.append((offset, n, b.label, b.node, b.kind))
            offset += n
        rows, lbg, ubg, eq, sources = [], [], [], [], []
        r = 0
        for c in cblocks:
            n = int(c.expr.numel())
            rows.extend(c.labels)
            lbg.append(c.lb)
            ubg.append(c.ub)
            eq.append(c.equality)
            if c.source is not None:
                sources.append((c.source[0], np.arange(r, r + n), np.asarray(c.source[1], int)))
            r += n

        def cat(a: list) -> np.ndarray:
            return np.concatenate(a) if a else np.zeros(0)

        return cls(
            nw=offset, ng=r,
            x_idx=np.array(x_idx, int).reshape(-1, nx), x_tau=np.array(x_tau, float),
            u_idx=np.array(u_idx, int).reshape(len(u_idx), nu), u_tau=np.array(u_tau, float),
            tf_idx=np.array(tf_idx, int), var_labels=labels,
            v_idx=np.array(v_idx, int).reshape(len(v_idx), -1) if v_idx else np.zeros((0, 0), int),
            z_blocks=z_blocks,
            lbg=cat(lbg), ubg=cat(ubg), equality=cat(eq).astype(bool), row_labels=rows,
            sources=sources,
        )
