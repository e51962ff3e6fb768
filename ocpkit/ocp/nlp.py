"""The assembly layer: decision variables and constraint rows in stage order, and the solver call.

Transcriptions declare SX variables and constraints through `NLPBuilder`, tagged with their
stage so that the finished NLP is laid out stage by stage (what structure-exploiting
solvers such as fatrop need), whatever order they were declared in. `NLPBuilder.finish`
returns an `NLP`: the CasADi ``nlpsol`` built once, plus index maps that turn an OCP's
current numbers (bounds, boundary values, guesses) into the solver's inputs, so a re-solve
with new values builds nothing.

Why not ``casadi.Opti``: Opti assembles in MX and adds per-solve overhead (about 15 ms for
P1 against about 5 ms for a direct ``nlpsol`` call, see PERFORMANCE.md); SX assembly here is
expanded by construction, keeps a name for every constraint row, and lays out stages for
fatrop. The vocabulary (variables, ``subject_to``, parameters) is Opti's.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .fastcall import BufferedCall
from .quiet import build_nlpsol, no_banner
from .repeatable import fresh_instance, needs_fresh_instance
from .scaling import solver_problem, wrap_call

__all__ = ["NLPBuilder", "NLP", "VarBlock", "ConBlock"]

# Declaration order inside a stage, as fatrop wants it: variables (states before controls),
# then the gap-closing constraint, then initial, path and terminal constraints.
# A free final time carried stage-wise is a state for fatrop, so it comes with the states.
PRIO_STATE, PRIO_TIME, PRIO_CONTROL, PRIO_AUX = 0, 1, 2, 3  # AUX: collocation states
PRIO_DYNAMICS, PRIO_INITIAL, PRIO_PATH, PRIO_FINAL = 0, 1, 2, 3


# Settings for a warm start from a nearby solution. IPOPT: start at the given point and
# multipliers, pushed only slightly off the bounds, with a small barrier parameter. fatrop
# (which takes no multipliers from CasADi): a small barrier parameter. 1e-6, two decades
# above the tolerance, was the best of 1e-4 ... 1e-8 on P1 (alpha 1 -> 0.5 ... 3) and the P3
# plan (weight 1 -> 0.7 ... 2), never worse and reaching the same optimum as a cold solve;
# P1 after alpha 1 -> 1.2: IPOPT 3 iterations (14 cold), fatrop 5 (11 at its default).
WARM_OPTIONS = {
    "ipopt": {
        "warm_start_init_point": "yes",
        "mu_init": 1e-6,
        "warm_start_bound_push": 1e-6,
        "warm_start_bound_frac": 1e-6,
        "warm_start_slack_bound_push": 1e-6,
        "warm_start_slack_bound_frac": 1e-6,
        "warm_start_mult_bound_push": 1e-6,
    },
    "fatrop": {"mu_init": 1e-6},
}


@dataclass
class VarBlock:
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
        #: The horizon's start time (physical time of node 0): None (0) for a single OCP,
        #: a symbol for a phase of a `Trajectory` (`ocpkit.ocp.phases`).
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
        lb = np.full(n, float(lb)) if np.isscalar(lb) else np.array(lb, dtype=float).reshape(n)
        ub = np.full(n, float(ub)) if np.isscalar(ub) else np.array(ub, dtype=float).reshape(n)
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
        self.f = self.f + expr

    def finish(
        self, X: ca.SX, U: ca.SX, tf: ca.SX, *, plugin: str, options: dict, name: str,
        nx: int, nu: int, equality_flags: bool = False, jit: bool = False,
    ) -> "NLP":
        """Order everything by stage, build the ``nlpsol`` and the index maps."""
        order = sorted(range(len(self.vars)), key=lambda i: (self.vars[i].stage, self.vars[i].prio, i))
        blocks = [self.vars[i] for i in order]
        corder = sorted(range(len(self.cons)), key=lambda i: (self.cons[i].stage, self.cons[i].prio, i))
        cblocks = [self.cons[i] for i in corder]
        w = ca.vertcat(*[b.sym for b in blocks])
        g = ca.vertcat(*[c.expr for c in cblocks]) if cblocks else self.sym(0, 1)
        maps = _IndexMaps.from_blocks(blocks, cblocks, nx, nu)
        opts = dict(options)
        if equality_flags:
            opts["equality"] = [bool(e) for e in maps.equality]
        problem, scaling = solver_problem(w, self.f, g, self.p, plugin)
        solver = build_nlpsol(name, plugin, problem, opts)
        source = problem
        if jit:
            from .jit import compiled_source

            library = compiled_source(solver, name)
            if library is not None:
                try:
                    solver, source = build_nlpsol(name, plugin, library, opts), library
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
                   control_roots=None if self.control_points is None else self.control_points[0])


# IPOPT's derivative functions by their names inside a solver, and the options that take them.
_DERIVATIVES = {"nlp_grad_f": "grad_f", "nlp_jac_g": "jac_g", "nlp_hess_l": "hess_lag"}


def _derivative_options(solver: ca.Function) -> dict[str, ca.Function]:
    """The derivative functions `solver` generated, as options for another IPOPT instance.

    A second instance of the same NLP would otherwise differentiate and build them again
    (P1 at N = 50: 12 ms, against 5 ms with them given).
    """
    out = {}
    for name, option in _DERIVATIVES.items():
        try:
            out[option] = solver.get_function(name)
        except RuntimeError:  # not generated (a quasi-Newton Hessian has no hess_l)
            continue
    return out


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
        x_bounds, u_bounds : (ndarray (nx,), ndarray (nx,)), (ndarray (nu,), ndarray (nu,))
        tf_bounds : (float, float)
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
                x_idx.append(idx), x_tau.append(b.tau)
            elif b.kind == "u":
                u_idx.append(idx), u_tau.append(b.tau)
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
            lbg.append(c.lb), ubg.append(c.ub), eq.append(c.equality)
            if c.source is not None:
                sources.append((c.source[0], np.arange(r, r + n), np.asarray(c.source[1], int)))
            r += n
        cat = (lambda a: np.concatenate(a) if a else np.zeros(0))
        return cls(
            nw=offset, ng=r,
            x_idx=np.array(x_idx, int).reshape(-1, nx), x_tau=np.array(x_tau, float),
            u_idx=np.array(u_idx, int).reshape(-1, nu), u_tau=np.array(u_tau, float),
            tf_idx=np.array(tf_idx, int), var_labels=labels,
            v_idx=np.array(v_idx, int).reshape(len(v_idx), -1) if v_idx else np.zeros((0, 0), int),
            z_blocks=z_blocks,
            lbg=cat(lbg), ubg=cat(ubg), equality=cat(eq).astype(bool), row_labels=rows,
            sources=sources,
        )


@dataclass
class NLP:
    """A built NLP: the solver, the trajectory map and the index maps. Built once, solved often."""

    solver: ca.Function
    traj: ca.Function
    maps: _IndexMaps
    w: ca.SX
    g: ca.SX
    f: ca.SX
    p: ca.SX
    build_time: float = 0.0
    n_solves: int = 0
    control_roots: np.ndarray | None = None
    # Set by `OCP.build`: the cache key, the problem, the transcription and solver preset.
    key: tuple | None = None
    spec: Any = field(default=None, repr=False)
    transcription: Any = None
    preset: Any = None
    default_start: tuple | None = field(default=None, repr=False)
    options: dict = field(default_factory=dict, repr=False)
    #: Indices of X, U and tf in the variables when they are plain variables (then
    #: unpacking a solution is indexing, not a function call).
    picks: np.ndarray | None = field(default=None, repr=False)
    #: ``(indices, Function(w, p))``: start values of carried copies from the others.
    carried: tuple | None = field(default=None, repr=False)
    #: What the solvers are built from: the symbolic problem, or a compiled library's path.
    source: Any = field(default=None, repr=False)
    #: The objective scaling the solver needs from its caller (`ocpkit.ocp.scaling`), or None.
    scaling: Any = field(default=None, repr=False)
    _warm: ca.Function | None = field(default=None, repr=False)
    _sizes: dict | None = field(default=None, repr=False)
    _calls: dict = field(default_factory=dict, repr=False)  # BufferedCall per instance
    _node_tau: np.ndarray | None = field(default=None, repr=False)
    _duals: Any = field(default=None, repr=False)
    #: For `ocpkit.ocp.sampling`: where the collocation states sit (``()``: none).
    sampling: Any = field(default=None, repr=False)

    def dual_layout(self) -> Any:
        """Where each multiplier sits (`ocpkit.ocp.duals.DualLayout`), computed once."""
        if self._duals is None:
            from .duals import dual_layout

            self._duals = dual_layout(self.maps, self.node_tau)
        return self._duals

    @property
    def node_tau(self) -> np.ndarray:
        """The transcription's node positions in [0, 1], shape (N+1,), computed once."""
        if self._node_tau is None:
            tau = np.array(self.transcription.tau, dtype=float)
            tau.setflags(write=False)
            self._node_tau = tau
        return self._node_tau

    @property
    def layout(self) -> tuple:
        """What a warm start must match: transcription and sizes (the variable order is the
        same for every solver of equal size, so IPOPT's multipliers can start SQP)."""
        return (self.transcription.key(), self.preset.stagewise, self.maps.nw, self.maps.ng)

    def warm_solver(self) -> ca.Function:
        """The solver for warm starts from a nearby solution (`OCP.build` builds it).

        An interior-point method restarted at a solution with its default initial barrier
        parameter first walks away from it; the warm instance starts with a small one
        (and, for IPOPT, from the given multipliers, which IPOPT ignores unless
        ``warm_start_init_point`` is set). These options are fixed when a solver is
        created, hence a second instance. SQP takes the multipliers as they are.
        """
        warm = WARM_OPTIONS.get(self.preset.plugin)
        if warm is None:
            return self.solver
        if self._warm is None:
            plugin = self.preset.plugin
            opts = dict(self.options)
            inner = dict(warm)
            inner.update(opts.get(plugin, {}))
            opts[plugin] = inner
            if plugin == "ipopt":  # reuse the derivative functions the main instance made
                opts.update(_derivative_options(self.solver))
            self._warm = build_nlpsol(self.solver.name() + "_warm", plugin, self.source, opts)
        return self._warm

    def call(self, inputs: dict[str, np.ndarray], *, warm: bool = False) -> tuple[dict, dict]:
        """Run the solver (the warm instance if `warm`) on numpy inputs, without conversions.

        Parameters
        ----------
        inputs : dict of str to ndarray
            ``x0, p, lbx, ubx, lbg, ubg`` and optionally ``lam_x0, lam_g0``.
        warm : bool
            Use `warm_solver`.

        Returns
        -------
        outputs : dict of str to ndarray
            ``x (nw,), f (1,), g (ng,), lam_x (nw,), lam_g (ng,), lam_p (np,)``.
        stats : dict
            The solver's statistics of this call.
        """
        solver = self.warm_solver() if warm else self.solver
        caller = self._calls.get(warm)
        if self.preset is not None and needs_fresh_instance(self.preset.plugin, self.options):
            solver = fresh_instance(solver, self.source, self.options)  # see repeatable.py
            caller = None
        if caller is None or caller.fn is not solver:
            caller = self._calls[warm] = wrap_call(BufferedCall(solver), self.scaling)
            with no_banner(self.preset is not None and self.preset.plugin == "sqpmethod"):
                return caller(inputs)  # the first call makes the call memory (and qpOASES)
        return caller(inputs)

    def trajectory(self, w: np.ndarray, pv: np.ndarray) -> list[np.ndarray]:
        """`traj` evaluated at the variables `w` (nw,) and parameters `pv` (np,): ``X (nx, N+1),
        U (nu, N), tf (1, 1)`` and, for interpolated controls, their samples (nu, N*d)."""
        caller = self._calls.get("traj")
        if caller is None:
            dense = all(self.traj.sparsity_out(i).is_dense() for i in range(self.traj.n_out()))
            caller = self._calls["traj"] = BufferedCall(self.traj) if dense else False
        if caller is False:  # structural zeros: the plain call keeps the shapes right
            return [np.asarray(v, dtype=float) for v in self.traj(w, pv)]
        outs, _ = caller(dict(zip(self.traj.name_in(), (w, pv))))
        return [outs[name].reshape(self.traj.size_out(i), order="F")
                for i, name in enumerate(self.traj.name_out())]

    def sizes(self) -> dict[str, int]:
        """Numbers of variables, constraints and Jacobian / Hessian nonzeros (computed once)."""
        if self._sizes is None:
            jac = self._nnz("nlp_jac_g")
            hess = self._nnz("nlp_hess_l")
            if jac is None:
                jac = int(ca.jacobian(self.g, self.w).nnz())
            if hess is None:
                lam = type(self.g).sym("lam", self.g.numel())
                hess = int(ca.triu(ca.hessian(self.f + ca.dot(lam, self.g), self.w)[0]).nnz())
            self._sizes = {
                "n_variables": self.maps.nw, "n_constraints": self.maps.ng,
                "nnz_jacobian": jac, "nnz_hessian": hess,
            }
        return self._sizes

    def _nnz(self, fname: str) -> int | None:
        try:
            fun = self.solver.get_function(fname)
        except RuntimeError:  # not every plugin builds this function
            return None
        sp = fun.sparsity_out(fun.n_out() - 1)
        return int(ca.triu(ca.DM.ones(sp)).nnz()) if fname == "nlp_hess_l" else int(sp.nnz())

    def row_label(self, i: int) -> str:
        return self.maps.row_labels[i]

    def var_label(self, i: int, state_names, control_names) -> str:
        for start, n, label, node, kind in self.maps.var_labels:
            if start <= i < start + n:
                j = i - start
                if kind == "x" and n == len(state_names):
                    return f"bound on {label} {state_names[j]} at node {node}"
                if kind == "u" and n == len(control_names):
                    return f"bound on control {control_names[j]} at node {node}"
                if kind == "tf":
                    return "bound on final time"
                return f"bound on {label} {j} at node {node}"
        return f"bound on variable {i}"
