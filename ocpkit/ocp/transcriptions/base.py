"""The `Transcription` strategy base: what every transcription shares.

A transcription turns a `ProblemSpec` (the OCP's functions, with no numbers) into an NLP
through `NLPBuilder`. The base class does the parts that do not depend on the method: the
time grid, a free final time, boundary conditions, path constraints at the nodes, the
terminal cost. A concrete transcription implements one hook, `_transcribe`, and is
otherwise data (its constructor arguments).
"""

from __future__ import annotations

import copy

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validation import MAX_INTERVALS, check_int
from ...errors import OCPDefinitionError
from ..nlp.builder import NLP, PRIO_DYNAMICS, PRIO_FINAL, PRIO_INITIAL, PRIO_PATH, NLPBuilder
from ..solvers.base import Solver
from ..statement.spec import ProblemSpec
from .globals import Globals
from .interpolant import Interpolant

__all__ = ["Transcription", "check_mesh"]


def check_mesh(mesh: ArrayLike | None, N: int) -> NDArray[np.float64]:
    """Interval fractions, shape (N,), positive and summing to 1 (uniform when None)."""
    if mesh is None:
        return np.full(N, 1.0 / N)
    if isinstance(mesh, (str, bytes)):
        raise OCPDefinitionError(f"`mesh` must be {N} interval fractions, got {mesh!r}")
    try:
        m = np.asarray(mesh, dtype=float)
    except (TypeError, ValueError):
        raise OCPDefinitionError(f"`mesh` must be {N} numeric fractions, got {mesh!r}") from None
    if m.shape != (N,):
        raise OCPDefinitionError(
            f"`mesh` must have shape ({N},) (one fraction per interval), got {m.shape}")
    if not np.all(np.isfinite(m)) or np.any(m <= 0):
        raise OCPDefinitionError("`mesh` fractions must be finite and > 0")
    if abs(m.sum() - 1.0) > 1e-9:
        raise OCPDefinitionError(f"`mesh` fractions must sum to 1, got {m.sum():.12g}")
    return m


class Transcription:
    """Base class of transcriptions.

    A concrete transcription is a small value object (its constructor stores and checks
    ``N``, ``mesh`` and its method's settings) that fulfils this contract; the rest of
    ocpkit asks it, never probes it:

    1. **Transcribe** (`_transcribe`, the one hook): ``_transcribe(spec, nlp, Ts, gl)``
       declares the decision variables through ``nlp.variable`` (tagged with their stage,
       their position ``tau`` in the horizon and a variable label), the dynamics rows
       (stage ``k``, priority ``PRIO_DYNAMICS``), and returns ``(X, U, J, Q)``: the states
       at the N+1 nodes (shape (nx, N+1)), the controls of the N intervals (shape
       (nu, N)), the running cost (a scalar) and each interval's quadrature of the
       integrals (a list of N (nE, 1), or None without integrals). `gl`
       (`ocpkit.ocp.transcriptions.globals.Globals`) gives the time at each node and the
       design variables at each stage; `step_lengths` the interval lengths. Everything
       else (free final time, boundary conditions, path constraints at the nodes when
       `path_at_nodes`, terminal cost) is done by `transcribe` in this base class. Data
       that shape the build: `state_bounds_as_constraints`, `stagewise_capable`,
       `path_at_nodes`, `needs_mx`, `solver_defaults`, `check_spec`.
    2. **Interpolant** (`interpolant`): how `Solution.x_at` samples the states between the
       nodes, an `Interpolant` (a polynomial through the node and points the NLP holds, a
       step function run from the interval's first node, or straight lines). Controls are
       piecewise constant (``sol.u``) unless `_transcribe` sets ``nlp.control_points =
       (roots (d,), values (nu, N d))``: then `Solution.u_at` follows the polynomial through
       the values at those roots of each interval.
    3. **Order** (`error_order`): the power of the step length with which the state error
       between the nodes shrinks; mesh refinement (`ocpkit.ocp.refine`) splits an interval
       by it.
    4. **Other meshes and degrees** (`with_mesh`, `with_degree`): a copy on another mesh
       (refinement's next round), or of another polynomial degree; `degree` is None for a
       method without one, whose `with_degree` raises `OCPDefinitionError`.
    5. **Keys** (`method_key`, `key`): `method_key` returns the method's settings apart
       from ``N`` and the mesh as a hashable tuple, the class name first; two
       transcriptions with equal method keys differ in their mesh only, so a solution of
       one starts the other with its multipliers matched by row label
       (`ocpkit.ocp.nlp.duals`). `key` adds ``N`` and the mesh (``(name, N, mesh, *settings)``);
       two equal keys give the same NLP, so an OCP caches one NLP per key.
    6. **Row labels**: every constraint row and variable gets a label, and the labels
       follow one grammar, ``FAMILY at interval K[, point J | , stage J]``, ``FAMILY at
       node K``, or a bare ``FAMILY`` for a row that is not in time (``initial state x``,
       ``final constraint 0``). FAMILY names what the row is and of which quantity
       (``continuity of x``, ``collocation of y``, ``path constraint 2``); rows of the
       same FAMILY on two meshes carry the same multiplier at the same time, and path
       constraints (FAMILY starting with ``path constraint``) are the ones whose
       multipliers are not carried. Variables are labelled by kind (``state``,
       ``control``, ``collocation state``, ...) and node.

    A new transcription is its module and a line of the registry
    (`ocpkit.ocp.transcriptions.registry`), which gives it a name for ``ocpkit solve
    --method`` and the benchmarks.
    """

    name = "transcription"

    #: Whether node states are expressions, not variables, so that state bounds must be
    #: constraint rows (single shooting).
    state_bounds_as_constraints = False
    #: Whether the NLP can be laid out stage by stage (for fatrop).
    stagewise_capable = True
    #: Whether `transcribe` places the path constraints at the nodes (a transcription that
    #: places them itself, at its collocation points, says False).
    path_at_nodes = True
    #: The polynomial degree of a method that has one (`with_degree` changes it), else None.
    degree: int | None = None
    #: The controls' shape inside an interval: "constant", or "linear" / "cubic" for a
    #: method that takes `controls=` (`control_shapes`), "collocated" for collocation's own.
    controls: str = "constant"

    @property
    def needs_mx(self) -> bool:
        """Whether the NLP must be assembled in MX (it calls a function with no SX form)."""
        return False

    def __init__(self, N: int, mesh: ArrayLike | None = None) -> None:
        self.N = check_int(N, "N", 1, MAX_INTERVALS)
        self.mesh = check_mesh(mesh, self.N)

    def solver_defaults(self, solver: Solver) -> dict:
        """Solver options this transcription suggests for `solver` (a `Solver`; the user's
        options override them).
        """
        return {}

    def method_key(self) -> tuple:
        """Hashable settings of the method apart from ``N`` and the mesh, the class name
        first (contract item 5); a subclass with settings appends them.
        """
        return (type(self).__name__,)

    def key(self) -> tuple:
        """Hashable settings that determine the NLP: ``(name, N, mesh, *settings)``."""
        name, *settings = self.method_key()
        return (name, self.N, tuple(self.mesh.tolist()), *settings)

    # -- what sampling and refinement ask (contract items 2 to 4) --------------------------
    def interpolant(self, nlp: NLP) -> Interpolant:
        """How `Solution.x_at` samples the states of `nlp`'s solutions between the nodes.

        The base class: straight lines between the nodes.
        """
        return Interpolant()

    @property
    def error_order(self) -> int:
        """The power of the step length the state error between the nodes shrinks with.

        The base class: 2 (piecewise-constant controls: the state error inside an
        interval is O(h^2) whatever the integrator's order at the nodes).
        """
        return 2

    def with_mesh(self, mesh: ArrayLike) -> "Transcription":
        """A copy on the mesh of interval fractions `mesh` (shape (N',), positive;
        normalized to sum to 1), with ``N = N'`` and every other setting kept.
        """
        m = np.asarray(mesh, dtype=float).reshape(-1)
        if m.size == 0:
            raise OCPDefinitionError("`mesh` must have at least one interval, got none")
        new = copy.copy(self)
        new.N = int(m.size)
        new.mesh = check_mesh(m / m.sum(), new.N)
        return new

    def with_degree(self, degree: int) -> "Transcription":
        """A copy of polynomial degree `degree`; a method without a degree raises."""
        raise OCPDefinitionError(
            f"`degree`: {type(self).__name__} has no polynomial degree to set (got "
            f"degree={degree!r}); refine its mesh instead")

    @property
    def tau(self) -> NDArray[np.float64]:
        """Node positions as fractions of the horizon, shape (N+1,)."""
        return np.concatenate([[0.0], np.cumsum(self.mesh)])

    def __repr__(self) -> str:
        return f"{type(self).__name__}(N={self.N})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Transcription) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())

    # -- the shared part ------------------------------------------------------------------
    def check_spec(self, spec: ProblemSpec) -> None:
        """Raise `OCPDefinitionError` if this transcription cannot hold `spec` (before
        anything is built).
        """

    def transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, *, stagewise: bool) -> tuple:
        """Build the NLP of `spec` into `nlp`; return ``(X, U, tf)`` as SX expressions."""
        self.check_spec(spec)
        N = self.N
        if spec.free_time:
            if stagewise:
                # fatrop: the final time as a state with zero dynamics, T_{k+1} = T_k.
                Ts = [nlp.variable(1, "tf", k, tau=self.tau[k], label="final time", node=k)
                      for k in range(N + 1)]
            else:
                T = nlp.variable(1, "tf", 0, label="final time")
                Ts = [T] * (N + 1)
        elif spec.tf_param is not None:  # a parametric horizon: an entry of p, no variable
            Ts = [nlp.p[spec.tf_param]] * (N + 1)
        else:
            Ts = [None] * (N + 1)
        gl = Globals(self.tau, spec, nlp, Ts, stagewise)
        X, U, J, Q = self._transcribe(spec, nlp, Ts, gl)
        if spec.free_time and stagewise:
            # Declared after the states' gap constraints: fatrop wants the stage's gap rows
            # in the order of the stage's states (x_k, then T_k).
            T_row = ca.horzcat(*Ts)
            gaps = ca.horzsplit(T_row[:, 1:] - T_row[:, :-1])
            for k in range(N):
                nlp.constrain(gaps[k], 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                              labels=[f"final time continuity at interval {k}"])
        x0, E, v_end = gl.close(nlp, X, Q)
        tf = Ts[-1] if Ts[-1] is not None else nlp.sym(spec.tf_fixed)
        names = spec.model.state_names
        if spec.initial_idx:
            idx = list(spec.initial_idx)
            nlp.constrain(X[idx, 0], 0.0, 0.0, stage=0, prio=PRIO_INITIAL,
                          labels=[f"initial state {names[i]}" for i in idx],
                          source=("initial", idx))
        if self.state_bounds_as_constraints and spec.bounded_idx:
            idx = list(spec.bounded_idx)
            for k in range(1, N + 1):
                nlp.constrain(X[idx, k], -np.inf, np.inf, stage=k, prio=PRIO_PATH,
                              labels=[f"bound on state {names[i]} at node {k}" for i in idx],
                              source=("state_bounds", idx))
        if spec.path is not None and self.path_at_nodes:
            m = spec.path_lb.size
            U_nodes = nlp.node_controls  # a shaped control's node values, else:
            if U_nodes is None:  # the last node takes the last control
                U_nodes = ca.horzcat(U, U[:, N - 1])
            nodes = range(N + 1)
            if isinstance(X, ca.SX):  # every node in one symbolic call
                values = ca.horzsplit(spec.path.map(N + 1)(X, U_nodes, gl.T(nodes), nlp.p,
                                                           gl.V(nodes)))
            else:
                values = [spec.path(X[:, k], U_nodes[:, k], gl.t(k), nlp.p, gl.v(k))
                          for k in nodes]
            rows = [np.arange(m)] * (N + 1)
            if not spec.path_at_initial:  # a measured x_0: only rows that involve u_0 hold there
                rows[0] = np.unique(np.array(spec.path.sparsity_jac(1, 0).get_triplet()[0], int))
            for k in range(N + 1):
                r = rows[k]
                v = values[k] if r.size == m else values[k][r.tolist()]
                nlp.constrain(v, spec.path_lb[r], spec.path_ub[r],
                              equality=spec.path_eq[r], stage=k, prio=PRIO_PATH,
                              labels=[f"path constraint {i} at node {k}" for i in r.tolist()])
        if spec.final_idx:
            idx = list(spec.final_idx)
            nlp.constrain(X[idx, N], 0.0, 0.0, stage=N, prio=PRIO_FINAL,
                          labels=[f"final state {names[i]}" for i in idx],
                          source=("final", idx))
        tf_expr = tf
        if spec.final is not None:
            m, nb = spec.final_lb.size, spec.n_boundary
            nlp.constrain(spec.final(X[:, N], tf_expr, x0, E, nlp.p, v_end), spec.final_lb,
                          spec.final_ub,
                          equality=spec.final_eq, stage=N, prio=PRIO_FINAL,
                          labels=[f"final constraint {i}" for i in range(m - nb)]
                          + [f"boundary constraint {i}" for i in range(nb)])
        nlp.add_objective(J)
        if spec.terminal is not None:
            nlp.add_objective(spec.terminal(X[:, N], tf_expr, x0, E, nlp.p, v_end))
        return X, U, tf_expr

    def step_lengths(self, spec: ProblemSpec, Ts: list) -> list:
        """Interval lengths ``h_k`` as SX (free time) or floats."""
        if Ts[0] is None:
            assert spec.tf_fixed is not None  # no final-time symbol: a fixed horizon
            return [float(spec.tf_fixed) * m for m in self.mesh]
        if Ts[0] is Ts[-1]:  # one final time for the whole horizon: one product
            return ca.horzsplit(Ts[0] * ca.DM(self.mesh).T)
        return ca.horzsplit(ca.horzcat(*Ts[:-1]) * ca.DM(self.mesh).T)

    # -- the hook -------------------------------------------------------------------------
    def _transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, Ts: list, gl: Globals) -> tuple:
        raise NotImplementedError
