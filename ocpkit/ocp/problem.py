"""`OCP`: the transcription-agnostic problem statement, and the solve loop around a built NLP.

Building and start points live in `ocpkit.ocp.session.core`; the terms beyond states and
controls (time, design variables, integrals, boundary relations) in `statement`.

The statement holds symbolic functions (cost, constraints) and numbers (boundary values,
bounds, parameter values) apart: a change of numbers re-solves the NLP already built; a
change of structure (a new constraint, another set of fixed states) builds a new one.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from .._validation import call_user, check_jit
from ..dynamics.model import Model, Named
from ..errors import OCPDefinitionError
from .nlp.builder import NLP
from .refine import Refinement
from .session.auto import build_auto, solve_auto
from .session.core import BuildCache, call_solver, other_mesh_duals, repaired_guess, start_point
from .session.core import build as build_nlp
from .session.guess import Guess, straight_line_guess
from .solution.sampling import attach_sampling
from .solution.solution import Solution
from .solvers.auto import AUTO, is_auto
from .solvers.base import Solver
from .statement.checks import check_cost_term
from .statement.horizon import FixedTime, FreeTime, ParametricTime, as_horizon
from .statement.numbers import NumberDeclarations
from .statement.relations import Rows, check_symbols, parse_relations
from .statement.spec import ProblemSpec
from .statement.terms import Terms, build_spec, scalar_expression
from .statement.view import StatementOwner, StatementView
from .transcriptions.base import Transcription

__all__ = ["OCP"]


class OCP(StatementOwner, NumberDeclarations):
    """An optimal control problem on a `Model`.

    Parameters
    ----------
    model : Model
    horizon : float or FixedTime or FreeTime or ParametricTime
        A float is a fixed final time; ``FreeTime(guess, lower, upper)`` a free one;
        ``ParametricTime(name, value)`` a fixed one that is the parameter `name`
        (`set_parameter` changes it without a rebuild).

    Examples
    --------
    >>> from ocpkit.dynamics import Unicycle
    >>> from ocpkit.ocp import OCP, FreeTime, MultipleShooting
    >>> ocp = OCP(Unicycle(), horizon=FreeTime(guess=20.0))
    >>> ocp.initial_state([0.0, 0.0, 1.5708])
    >>> ocp.final_state(x=5.0, y=5.0)
    >>> ocp.minimize(running=lambda x, u: 1 + u["v"] ** 2 + u["om"] ** 2)
    >>> sol = ocp.solve(MultipleShooting(N=20))
    """

    def __init__(self, model: Model,
                 horizon: float | FixedTime | FreeTime | ParametricTime) -> None:
        if not isinstance(model, Model):
            raise TypeError(f"`model` must be an ocpkit Model, got {type(model).__name__}")
        self.model = model
        self.horizon = as_horizon(horizon)
        nx, nu = model.nx, model.nu
        self._x_sym = ca.SX.sym("x", nx)
        self._u_sym = ca.SX.sym("u", nu)
        self._xf_sym = ca.SX.sym("xf", nx)
        self._tf_sym = ca.SX.sym("tf")
        self._initial: dict[int, float] = {}
        self._final: dict[int, float] = {}
        lo, hi = model.control_bounds_arrays()
        self._u_lb, self._u_ub = lo, hi
        self._x_lb, self._x_ub = np.full(nx, -np.inf), np.full(nx, np.inf)
        for name, (a, b) in model.state_bounds.items():
            i = model.state_index(name)
            self._x_lb[i], self._x_ub[i] = a, b
        self._params: dict[str, ca.SX] = {}
        self._param_values: dict[str, np.ndarray] = {}
        self._running: ca.SX | None = None
        self._terminal: ca.SX | None = None
        self._path: list[Rows] = []
        self._path_at: list[str] = []  # "nodes" or "substeps", one per entry of `_path`
        self._final_cons: list[Rows] = []
        self._terms = Terms(model)  # time, design variables, integrals, boundary rows
        self._version = 0
        self._builds = BuildCache()  # the NLPs built, by key and by the request as given
        if isinstance(self.horizon, ParametricTime):  # the horizon is a parameter
            self._terms.check_new_name(self.horizon.name, "ParametricTime", self._params)
            self.parameter(self.horizon.name, self.horizon.value)

    @property
    def statement(self) -> StatementView:
        """The statement, read-only: its numbers, symbols, `ProblemSpec` and start vectors
        (what the layers that build and solve it read).
        """
        # A new view each time (a small object): held by the OCP it would make a reference
        # cycle, and an OCP (its NLPs, their loaded libraries) would wait for the collector.
        return StatementView(self)

    @property
    def n_builds(self) -> int:
        """How many NLPs this OCP has built."""
        return self._builds.n_builds

    def unbuilt_copy(self) -> OCP:
        """A shallow copy of this OCP without the NLPs it built (for another process, which
        builds its own: the statement is shared, the build cache is new).
        """
        clone = copy.copy(self)
        clone._builds = BuildCache()
        return clone

    # -- time, design variables, integrals, boundary relations ---------------------------
    @property
    def t(self) -> ca.SX:
        """The time, an SX scalar (0 at the horizon's start), for running costs, path
        constraints and integrands: each node, collocation point or integrator stage sees
        its own time; a free final time scales it. At the end use ``tf``.
        """
        return self._terms.t

    def variable(self, name: str, guess: ArrayLike = 0.0, lower: ArrayLike = -np.inf,
                 upper: ArrayLike = np.inf) -> ca.SX:
        """Declare a static decision variable, optimized with the trajectory.

        Parameters
        ----------
        name : str
            A new name; the name of a model parameter optimizes that parameter.
        guess, lower, upper : float or array_like, shape (n,)
            Its guess and bounds (numbers: changed without a rebuild is not offered; a
            scalar applies to every entry).

        Returns
        -------
        casadi.SX, shape (n, 1)
            Usable wherever states are; its optimum is ``sol.variables[name]``.
        """
        sym = self._terms.add_variable(name, guess, lower, upper, self._params)
        self._version += 1
        return sym

    def integral(self, integrand: Callable) -> ca.SX:
        """The integral over the horizon of ``integrand(x, u)`` (may read `t`, parameters
        and variables), by the transcription's own quadrature.

        Returns
        -------
        casadi.SX, shape (1, 1)
            A symbol for the terminal cost, final and boundary constraints.
        """
        out = call_user(integrand, self._views(), "integrand", "(x, u)")
        expr = scalar_expression(out, "integrand")
        self._terms.check("integrand", expr, node=True)
        check_cost_term(expr, "integrand", self._views(), self._known_symbols(True))
        sym = self._terms.add_integral(expr)
        self._version += 1
        return sym

    def subject_to_boundary(self, constraint: Callable) -> None:
        """Add a boundary constraint ``constraint(x0, xf, tf)`` (a relation), relating the
        initial and the final state (a periodic orbit: ``x0["pos"] == xf["pos"]``).
        """
        names = self.model.state_names
        x0 = Named(self._terms.x0, names, "state")
        xf = Named(self._xf_sym, names, "state")
        result = call_user(constraint, (x0, xf, self._tf_sym), "constraint", "(x0, xf, tf)")
        what = f"boundary constraint {len(self._terms.boundary)}"
        rows = parse_relations(result, what)
        self._terms.check(what, rows.g, node=False)  # as subject_to_final: ocp.t, symbols
        check_symbols(what, rows.g, [self._xf_sym, self._tf_sym, self._known_symbols(False)])
        self._terms.boundary.append(rows)
        self._version += 1

    # -- cost and constraints -------------------------------------------------------------
    def _views(self):
        m = self.model
        return Named(self._x_sym, m.state_names, "state"), Named(self._u_sym, m.control_names,
                                                                 "control")

    def _scalar(self, fn: Callable, args: tuple, what: str) -> ca.SX:
        if not callable(fn):
            raise OCPDefinitionError(f"`{what}` must be a function, got {type(fn).__name__}")
        node = what == "running"
        out = scalar_expression(call_user(fn, args, what, "(x, u)" if node else "(xf, tf)"),
                                what)
        self._terms.check(f"{what} cost", out, node=node)  # ocp.t at the end: use tf
        check_cost_term(out, what, args, self._known_symbols(node))
        return out

    def _known_symbols(self, node: bool) -> ca.SX:
        """The symbols a term may read besides its arguments: parameters, design variables,
        and the time (at a node) or the integrals and x0 (at the end).
        """
        tm = self._terms
        extra = [self._p_sym(), tm.v] + ([tm.t] if node else [tm.E, tm.x0])
        return ca.vertcat(*[e for e in extra if e.numel()])

    def minimize(self, running: Callable | None = None, terminal: Callable | None = None) -> None:
        """Set the objective ``integral of running(x, u) dt + terminal(xf, tf)``.

        Parameters
        ----------
        running : callable, optional
            ``running(x, u)`` with named views ``x["..."]``, ``u["..."]``; a scalar.
        terminal : callable, optional
            ``terminal(xf, tf)``; a scalar.
        """
        if running is None and terminal is None:
            raise OCPDefinitionError("`minimize` needs a `running` or a `terminal` cost")
        x, u = self._views()
        self._running = self._scalar(running, (x, u), "running") if running is not None else None
        xf = Named(self._xf_sym, self.model.state_names, "state")
        self._terminal = (self._scalar(terminal, (xf, self._tf_sym), "terminal")
                          if terminal is not None else None)
        self._version += 1

    def subject_to_path(self, constraint: Callable, at: str = "nodes") -> None:
        """Add a path constraint ``constraint(x, u)`` (a relation), enforced at every node.

        With ``at="substeps"`` it holds between the nodes too: at every integrator substep
        of a fixed-step shooting interval (``substeps >= 2``), and at the collocation
        points of `DirectCollocation` (`ocpkit.ocp.transcriptions.substeps`).
        """
        if not isinstance(at, str) or at not in ("nodes", "substeps"):
            raise OCPDefinitionError(f"`at` must be 'nodes' or 'substeps', got {at!r}")
        if not callable(constraint):
            raise OCPDefinitionError(
                "`constraint` must be a function of (x, u) returning a relation")
        what = f"path constraint {len(self._path)}"
        rows = parse_relations(call_user(constraint, self._views(), "constraint", "(x, u)"),
                               what)
        self._terms.check(what, rows.g, node=True)
        check_symbols(what, rows.g, [self._x_sym, self._u_sym, self._known_symbols(True)])
        self._path.append(rows)
        self._path_at.append(at)
        self._version += 1

    def subject_to_final(self, constraint: Callable) -> None:
        """Add a final constraint ``constraint(xf, tf)`` (a relation)."""
        if not callable(constraint):
            raise OCPDefinitionError(
                "`constraint` must be a function of (xf, tf) returning a relation")
        xf = Named(self._xf_sym, self.model.state_names, "state")
        what = f"final constraint {len(self._final_cons)}"
        rows = parse_relations(call_user(constraint, (xf, self._tf_sym), "constraint",
                                            "(xf, tf)"), what)
        self._terms.check(what, rows.g, node=False)
        check_symbols(what, rows.g, [self._xf_sym, self._tf_sym, self._known_symbols(False)])
        self._final_cons.append(rows)
        self._version += 1

    # -- building -------------------------------------------------------------------------
    def _p_sym(self) -> ca.SX:
        return ca.vertcat(*self._params.values()) if self._params else ca.SX(0, 1)

    def _p_value(self) -> np.ndarray:
        vals = list(self._param_values.values())
        return np.concatenate(vals) if vals else np.zeros(0)

    def _spec(self, measured_initial: bool = False) -> ProblemSpec:
        return build_spec(self, measured_initial)

    def _bounded_states(self) -> tuple[int, ...]:
        return tuple(
            int(i) for i in np.nonzero(np.isfinite(self._x_lb) | np.isfinite(self._x_ub))[0])

    def build(self, transcription: Transcription, solver: str | Solver = AUTO,
              solver_options: Mapping[str, Any] | None = None, *, jit: bool | str = "auto",
              measured_initial: bool = False, start_time: bool = False) -> NLP:
        """Build (or fetch the cached) NLP for `transcription` and `solver` (``"auto"``:
        the solver `ocpkit.ocp.solvers.auto` picks for the problem).

        With ``jit=True`` the NLP's functions are compiled by the system C compiler and
        cached on disk (`ocpkit._casadi.jit`); without a compiler this warns and falls back.
        With ``jit="auto"`` (the default) they are compiled in the background from the
        first solve on and used once ready (`ocpkit.ocp.nlp.autojit`); ``jit=False`` never
        compiles. With ``measured_initial=True`` (`ocpkit.controllers.MPC`) every state is fixed at
        node 0 (values set at solve time) and path constraints skip node 0. With
        ``start_time=True`` (`ocpkit.controllers.MPC`) `t` is ``t0 + time in the
        horizon``, ``t0`` the NLP's last parameter.
        """
        jit = check_jit(jit, "jit")
        if is_auto(solver):
            return build_auto(self.statement, self._builds.choices, transcription,
                              solver_options, lambda s: self.build(
                                  transcription, s, solver_options, jit=jit,
                                  measured_initial=measured_initial, start_time=start_time))
        return build_nlp(self.statement, self._builds, transcription, solver, solver_options,
                         jit=jit, measured_initial=measured_initial, start_time=start_time)

    def to_function(self, transcription: Transcription, solver: str | Solver = AUTO,
                    solver_options: Mapping[str, Any] | None = None, **kwargs: Any) -> ca.Function:
        """The plan as a ``casadi.Function`` ``(x0, p) -> (u0, X, U, tf)``.

        See `ocpkit.ocp.export.to_function`.
        """
        from .export import to_function

        return to_function(self, transcription, solver, solver_options, **kwargs)

    # -- guesses --------------------------------------------------------------------------
    def default_guess(self) -> Guess:
        """The default guess: states on the straight line between the given boundary states,
        controls constant inside their bounds, the horizon's guess.

        A straight line through a point where a path constraint's gradient vanishes (the
        centre of a circular obstacle, say) leaves the solver without a side to push the
        path to; `solve` therefore moves violating nodes off the constraints, perpendicular
        to the line in a fixed direction (`ocpkit.ocp.session.guess.repair_guess`), so the result
        never depends on round-off.
        """
        return straight_line_guess(self._initial, self._final, (self._x_lb, self._x_ub),
                                   (self._u_lb, self._u_ub), self._tf_guess())

    def _tf_guess(self) -> float:
        """The horizon's guess: a parametric horizon's current value, else its guess."""
        if isinstance(self.horizon, ParametricTime):
            return float(self._param_values[self.horizon.name][0])
        return float(self.horizon.guess)

    def _repair_guess(self, guess: Guess, spec: ProblemSpec, node_tau: np.ndarray) -> Guess:
        """The default guess moved off violated path constraints (see `repair_guess`)."""
        return repaired_guess(self.statement, guess, spec, node_tau)

    # -- solving --------------------------------------------------------------------------
    def solve(
        self,
        transcription: Transcription,
        solver: str | Solver = AUTO,
        solver_options: Mapping[str, Any] | None = None,
        guess: Solution | Mapping[str, Any] | None = None,
        *,
        jit: bool | str = "auto",
        refine: float | Refinement | None = None,
    ) -> Solution:
        """Transcribe (once) and solve.

        Parameters
        ----------
        transcription : Transcription
            ``MultipleShooting(N=50)``, say.
        solver : {"auto", "ipopt", "fatrop", "sqpmethod"} or Solver
            ``"auto"``: picked by `ocpkit.ocp.solvers.auto`, IPOPT again if it fails
            (``sol.stats.solver_choice`` says why); a registered name or a `Solver`.
        solver_options : dict, optional
            Options checked against the solver's option names (see `ocpkit.ocp.solvers.registry`).
        guess : Solution or dict, optional
            A previous solution: a warm start, primal and dual values. From the same NLP
            they are taken as they are; from another mesh (N or `mesh`) of the same method
            they are interpolated, the multipliers matched by constraint label
            (`ocpkit.ocp.nlp.duals`); from another method only the states, controls and tf
            are. Or a dict with any of ``"x"``, ``"u"``, ``"tf"``, ``"variables"``.
        jit : bool or "auto", optional
            ``"auto"`` (default): the first solve runs interpreted while the NLP's functions
            compile in the background (cached on disk); later solves use them once ready.
            ``True``: compile first, waiting. ``False``: never compile. Without a C
            compiler: interpreted, with a warning.
        refine : float or Refinement, optional
            Refine the mesh until the relative state error between nodes is below this
            tolerance (`ocpkit.ocp.refine`); ``sol.stats.mesh_history`` lists the rounds.

        Returns
        -------
        Solution
            Also when the solver fails (``success=False``).
        """
        if refine is not None:
            from .refine import solve_refined

            return solve_refined(self, transcription, solver, solver_options, guess, jit, refine)
        if is_auto(solver):
            return solve_auto(self.statement, self._builds.choices, transcription,
                              solver_options, lambda s: self.solve(
                                  transcription, s, solver_options, guess, jit=jit))
        n_before = self.n_builds
        nlp = self.build(transcription, solver, solver_options, jit=jit)
        build_time = nlp.build_time if self.n_builds > n_before else 0.0
        return self._solve_built(nlp, guess, build_time)

    def _numbers(self, nlp: NLP) -> tuple:
        return self.statement.bounds(nlp)

    def _other_mesh_duals(self, nlp: NLP, guess) -> dict:
        """Multipliers of `guess` carried onto `nlp`'s mesh (`session.other_mesh_duals`)."""
        return other_mesh_duals(self.statement, nlp, guess)

    def _start(self, nlp: NLP, guess) -> tuple[np.ndarray, dict]:
        return start_point(self.statement, nlp, guess)


    def _solve_built(self, nlp: NLP, guess, build_time: float) -> Solution:
        from .session.diagnostics import make_solution

        bounds = self._numbers(nlp)
        w0, duals = self._start(nlp, guess)
        pv = self.statement.parameter_values
        res, stats, error, solve_time = call_solver(nlp, w0, pv, bounds, duals)
        sol = make_solution(self.statement, nlp, res, stats, error, w0, bounds, pv,
                            solve_time, build_time)
        attach_sampling(sol, nlp)  # what x_at needs, held by the solution itself
        return sol
