"""`OCP`: the transcription-agnostic problem statement, and the solve loop around a built NLP.

The statement holds symbolic functions (cost, constraints) and numbers (boundary values,
bounds, parameter values) apart: a change of numbers re-solves the NLP already built; a
change of structure (a new constraint, another set of fixed states) builds a new one.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_vector, call_user, check_bool, check_bounds_pair, check_name
from ..dynamics.model import Model, Named
from ..errors import OCPDefinitionError, OptionError
from .checks import check_cost_term, parameter_value
from .guess import Guess, repair_guess, resolve_guess, straight_line_guess
from .horizon import FixedTime, FreeTime, as_horizon
from .nlp import NLP, NLPBuilder
from .relations import Rows, check_symbols, parse_relations, stack_rows
from .solution import Solution
from .solvers import is_option_error, resolve_options, solver_preset
from .transcription import ProblemSpec, Transcription

__all__ = ["OCP"]


class OCP:
    """An optimal control problem on a `Model`.

    Parameters
    ----------
    model : Model
    horizon : float or FixedTime or FreeTime
        A float is a fixed final time; ``FreeTime(guess, lower, upper)`` a free one.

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

    def __init__(self, model: Model, horizon: float | FixedTime | FreeTime) -> None:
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
        self._final_cons: list[Rows] = []
        self._version = 0
        self._cache: dict[tuple, NLP] = {}
        self._quick: dict[tuple, NLP] = {}  # by the request as given, for re-solves
        self.n_builds = 0

    # -- boundary conditions and bounds ---------------------------------------------------
    def _values(self, values: ArrayLike | None, named: Mapping[str, float], what: str) -> dict[int, float]:
        names = self.model.state_names
        if values is not None and named:
            raise OCPDefinitionError(f"give `{what}` as a full vector or by name, not both")
        if values is not None:
            vec = as_vector(values, self.model.nx, what)
            return dict(enumerate(vec.tolist()))
        if not named:
            raise OCPDefinitionError(f"`{what}` needs a vector of length {self.model.nx} or state names")
        out = {}
        for name, v in named.items():
            out[check_name(name, names, "state")] = float(as_vector(v, 1, f"{what}[{name!r}]")[0])
        return out

    def initial_state(self, values: ArrayLike | None = None, **named: float) -> None:
        """Fix the initial state: a full vector, shape (nx,), or some states by name."""
        new = self._values(values, named, "initial_state")
        if set(new) != set(self._initial):
            self._version += 1
        self._initial = new

    def final_state(self, values: ArrayLike | None = None, **named: float) -> None:
        """Fix the final state: a full vector, shape (nx,), or some states by name (others free)."""
        new = self._values(values, named, "final_state")
        if set(new) != set(self._final):
            self._version += 1
        self._final = new

    @staticmethod
    def _pair(lower: float, upper: float, what: str) -> tuple[float, float]:
        return check_bounds_pair(lower, upper, what)

    def bound_state(self, name: str, lower: float = -np.inf, upper: float = np.inf) -> None:
        """Bound state `name` at every node: ``lower <= x[name] <= upper``."""
        i = check_name(name, self.model.state_names, "state")
        self._x_lb[i], self._x_ub[i] = self._pair(lower, upper, f"bound_state({name!r})")

    def bound_control(self, name: str, lower: float = -np.inf, upper: float = np.inf) -> None:
        """Bound control `name` (overrides the model's default bounds)."""
        i = check_name(name, self.model.control_names, "control")
        self._u_lb[i], self._u_ub[i] = self._pair(lower, upper, f"bound_control({name!r})")

    # -- parameters -----------------------------------------------------------------------
    def parameter(self, name: str, value: ArrayLike) -> ca.SX:
        """Declare a parameter: a symbol for cost and constraints, re-set without rebuilding.

        Parameters
        ----------
        name : str
        value : float or array_like, shape (n,)

        Returns
        -------
        casadi.SX, shape (n, 1)
        """
        if not isinstance(name, str) or not name.isidentifier():
            raise OCPDefinitionError(f"parameter `name` must be an identifier, got {name!r}")
        if name in self._params:
            raise OCPDefinitionError(f"parameter {name!r} is already declared")
        vec = parameter_value(value, name)
        sym = ca.SX.sym(name, vec.size)
        self._params[name] = sym
        self._param_values[name] = vec
        self._version += 1
        return sym

    def set_parameter(self, name: str, value: ArrayLike) -> None:
        """Set a parameter's value for the next solve (nothing is rebuilt)."""
        check_name(name, list(self._params), "parameter")
        n = self._param_values[name].size
        self._param_values[name] = as_vector(value, n, f"parameter {name!r} value")

    @property
    def parameters(self) -> dict[str, NDArray[np.float64]]:
        """Current parameter values by name (copies)."""
        return {k: v.copy() for k, v in self._param_values.items()}

    # -- cost and constraints -------------------------------------------------------------
    def _views(self):
        m = self.model
        return Named(self._x_sym, m.state_names, "state"), Named(self._u_sym, m.control_names, "control")

    def _scalar(self, fn: Callable, args: tuple, what: str) -> ca.SX:
        if not callable(fn):
            raise OCPDefinitionError(f"`{what}` must be a function, got {type(fn).__name__}")
        out = call_user(fn, args, what, "(x, u)" if what == "running" else "(xf, tf)")
        if isinstance(out, (int, float)) and not isinstance(out, bool):
            out = ca.SX(float(out))
        if not isinstance(out, (ca.SX, ca.DM)):
            raise OCPDefinitionError(f"`{what}` must return a scalar expression, got {type(out).__name__}")
        out = ca.SX(out)
        if out.numel() != 1:
            raise OCPDefinitionError(f"`{what}` must return a scalar, got shape {out.shape}")
        check_cost_term(out, what, args, self._p_sym())
        return out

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

    def subject_to_path(self, constraint: Callable) -> None:
        """Add a path constraint ``constraint(x, u)`` (a relation), enforced at every node."""
        if not callable(constraint):
            raise OCPDefinitionError("`constraint` must be a function of (x, u) returning a relation")
        what = f"path constraint {len(self._path)}"
        rows = parse_relations(call_user(constraint, self._views(), "constraint", "(x, u)"), what)
        check_symbols(what, rows.g, [self._x_sym, self._u_sym, self._p_sym()])
        self._path.append(rows)
        self._version += 1

    def subject_to_final(self, constraint: Callable) -> None:
        """Add a final constraint ``constraint(xf, tf)`` (a relation)."""
        if not callable(constraint):
            raise OCPDefinitionError("`constraint` must be a function of (xf, tf) returning a relation")
        xf = Named(self._xf_sym, self.model.state_names, "state")
        what = f"final constraint {len(self._final_cons)}"
        rows = parse_relations(call_user(constraint, (xf, self._tf_sym), "constraint", "(xf, tf)"),
                               what)
        check_symbols(what, rows.g, [self._xf_sym, self._tf_sym, self._p_sym()])
        self._final_cons.append(rows)
        self._version += 1

    # -- building -------------------------------------------------------------------------
    def _p_sym(self) -> ca.SX:
        return ca.vertcat(*self._params.values()) if self._params else ca.SX(0, 1)

    def _p_value(self) -> np.ndarray:
        vals = list(self._param_values.values())
        return np.concatenate(vals) if vals else np.zeros(0)

    def _spec(self) -> ProblemSpec:
        p = self._p_sym()
        x, u, xf, tf = self._x_sym, self._u_sym, self._xf_sym, self._tf_sym
        pg, plb, pub, peq = stack_rows(self._path)
        fg, flb, fub, feq = stack_rows(self._final_cons)
        check_symbols("running cost", self._running, [x, u, p])
        check_symbols("terminal cost", self._terminal, [xf, tf, p])
        check_symbols("path constraint", pg, [x, u, p])
        check_symbols("final constraint", fg, [xf, tf, p])

        def fun(name, ins, expr):
            return ca.Function(name, ins, [expr]) if expr is not None else None

        return ProblemSpec(
            model=self.model, p=p, p_model=ca.DM(self.model.param_values),
            running=fun("L", [x, u, p], self._running), terminal=fun("M", [xf, tf, p], self._terminal),
            path=fun("G", [x, u, p], pg), path_lb=plb, path_ub=pub, path_eq=peq,
            final=fun("H", [xf, tf, p], fg), final_lb=flb, final_ub=fub, final_eq=feq,
            initial_idx=tuple(sorted(self._initial)), final_idx=tuple(sorted(self._final)),
            bounded_idx=self._bounded_states(), free_time=self.horizon.free,
            tf_fixed=None if self.horizon.free else float(self.horizon.tf),
        )

    def _bounded_states(self) -> tuple[int, ...]:
        return tuple(int(i) for i in np.nonzero(np.isfinite(self._x_lb) | np.isfinite(self._x_ub))[0])

    def _key(self, transcription: Transcription, solver: str, options: dict, jit: bool) -> tuple:
        return (self._version, transcription.key(), solver, repr(sorted(options.items())),
                self.horizon if not self.horizon.free else "free", self._bounded_states(), jit)

    def build(self, transcription: Transcription, solver: str = "ipopt",
              solver_options: Mapping[str, Any] | None = None, *, jit: bool = False) -> NLP:
        """Build (or fetch the cached) NLP for `transcription` and `solver`.

        With ``jit=True`` the NLP's functions are compiled by the system C compiler and
        cached on disk (`ocpkit.ocp.jit`); without a compiler this warns and falls back.
        """
        check_bool(jit, "jit")
        if not isinstance(transcription, Transcription):
            raise TypeError(
                f"`transcription` must be a Transcription such as MultipleShooting(N=50), "
                f"got {type(transcription).__name__}"
            )
        try:  # the re-solve path: the same request as before, nothing to check again
            quick = (self._version, transcription.key(), solver, repr(solver_options),
                     bool(jit), self._bounded_states())
            nlp = self._quick.get(quick)
        except TypeError:  # unhashable options: take the full path
            quick, nlp = None, None
        if nlp is not None:
            return nlp
        preset = solver_preset(solver)
        options = resolve_options(preset, solver_options,
                                  suggested=transcription.solver_defaults(preset.name))
        if preset.stagewise and not transcription.stagewise_capable:
            raise OCPDefinitionError(
                f"{preset.name} needs a stage-wise NLP (states as variables at every node); "
                f"{type(transcription).__name__} has none. Use MultipleShooting or "
                f"DirectCollocation with {preset.name}, or solver='ipopt'."
            )
        key = self._key(transcription, solver, options, bool(jit))
        nlp = self._cache.get(key)
        if nlp is not None:
            if quick is not None:
                self._quick[quick] = nlp
            return nlp
        t0 = time.perf_counter()
        spec = self._spec()
        p = ca.MX.sym("p", spec.p.numel()) if transcription.needs_mx else spec.p
        builder = NLPBuilder(p)
        X, U, tf = transcription.transcribe(spec, builder, stagewise=preset.stagewise)
        nlp = builder.finish(
            X, U, tf, plugin=preset.plugin, options=options, name=f"ocp_{transcription.name}",
            nx=self.model.nx, nu=self.model.nu, equality_flags=preset.equality_flags,
            jit=bool(jit),
        )
        nlp.key, nlp.spec, nlp.transcription, nlp.preset = key, spec, transcription, preset
        nlp.warm_solver()  # built now, so that a warm start builds nothing
        nlp.build_time = time.perf_counter() - t0
        self._cache[key] = nlp
        if quick is not None:
            self._quick[quick] = nlp
        self.n_builds += 1
        return nlp

    # -- guesses --------------------------------------------------------------------------
    def default_guess(self) -> Guess:
        """The default guess: states on the straight line between the given boundary states,
        controls constant inside their bounds, the horizon's guess.

        A straight line through a point where a path constraint's gradient vanishes (the
        centre of a circular obstacle, say) leaves the solver without a side to push the
        path to; `solve` therefore moves violating nodes off the constraints, perpendicular
        to the line in a fixed direction (`ocpkit.ocp.guess.repair_guess`), so the result
        never depends on round-off.
        """
        return straight_line_guess(self._initial, self._final, (self._x_lb, self._x_ub),
                                   (self._u_lb, self._u_ub), float(self.horizon.guess))

    def _repair_guess(self, guess: Guess, spec: ProblemSpec, node_tau: np.ndarray) -> Guess:
        """The default guess moved off violated path constraints (see `repair_guess`)."""
        if spec.path is None:
            return guess
        return repair_guess(guess, spec.path(self._x_sym, self._u_sym, spec.p),
                            (self._x_sym, self._u_sym, spec.p), self._p_value(),
                            spec.path_lb, spec.path_ub, node_tau)

    # -- solving --------------------------------------------------------------------------
    def solve(
        self,
        transcription: Transcription,
        solver: str = "ipopt",
        solver_options: Mapping[str, Any] | None = None,
        guess: Solution | Mapping[str, Any] | None = None,
        *,
        jit: bool = False,
    ) -> Solution:
        """Transcribe (once) and solve.

        Parameters
        ----------
        transcription : Transcription
            ``MultipleShooting(N=50)``, say.
        solver : {"ipopt", "fatrop", "sqpmethod"}
        solver_options : dict, optional
            Options checked against the solver's option names (see `ocpkit.ocp.solvers`).
        guess : Solution or dict, optional
            A previous solution: a warm start, primal and dual values. From the same NLP
            they are taken as they are; from another mesh (N or `mesh`) of the same method
            they are interpolated, the multipliers matched by constraint label
            (`ocpkit.ocp.duals`); from another method only the states, controls and tf
            are. Or a dict with any of ``"x"``, ``"u"``, ``"tf"``.
        jit : bool, optional
            Compile the NLP's functions with the system C compiler (cached on disk; falls
            back with a warning when no compiler is present).

        Returns
        -------
        Solution
            Also when the solver fails (``success=False``).
        """
        n_before = self.n_builds
        nlp = self.build(transcription, solver, solver_options, jit=jit)
        build_time = nlp.build_time if self.n_builds > n_before else 0.0
        return self._solve_built(nlp, guess, build_time)

    def _numbers(self, nlp: NLP):
        return nlp.maps.bounds((self._x_lb, self._x_ub), (self._u_lb, self._u_ub),
                               (self.horizon.lower, self.horizon.upper),
                               self._initial, self._final)

    @property
    def _origin(self) -> tuple:
        """Which statement of this OCP a solution solved (a changed statement, another id)."""
        return (id(self), self._version)

    def _other_mesh_duals(self, nlp: NLP, guess) -> dict:
        """Multipliers of `guess` carried onto `nlp`'s mesh, if it solved this statement with
        the same transcription family and solver layout (else none: a primal-only start)."""
        if not (isinstance(guess, Solution) and guess._lam_g is not None
                and guess._lam_x is not None and guess._origin == self._origin
                and guess._nlp is not None):
            return {}
        old = guess._nlp()
        if old is None or old.preset.stagewise != nlp.preset.stagewise:
            return {}
        k_old, k_new = old.transcription.key(), nlp.transcription.key()
        if k_old[0] != k_new[0] or k_old[3:] != k_new[3:]:
            return {}
        from .duals import transfer_duals

        lam_x, lam_g = transfer_duals(old.dual_layout(), guess._lam_x, guess._lam_g,
                                      nlp.dual_layout())
        return {"lam_x0": lam_x, "lam_g0": lam_g}

    def _start(self, nlp: NLP, guess) -> tuple[np.ndarray, dict]:
        m = nlp.maps
        if (isinstance(guess, Solution) and guess._layout == nlp.layout
                and guess._w is not None and guess._lam_g is not None):
            return guess._w.copy(), {"lam_x0": guess._lam_x, "lam_g0": guess._lam_g}
        tau = nlp.node_tau
        if guess is None:
            # The default guess depends only on numbers of the statement: cache it per NLP.
            key = (tuple(sorted(self._initial.items())), tuple(sorted(self._final.items())),
                   self._x_lb.tobytes(), self._x_ub.tobytes(), self._u_lb.tobytes(),
                   self._u_ub.tobytes(), self._p_value().tobytes(), self.horizon.guess)
            cached = nlp.default_start
            if cached is not None and cached[0] == key:
                return cached[1].copy(), {}
        g = resolve_guess(guess, self.default_guess(), tau, self.model.nx, self.model.nu)
        if guess is None:
            g = self._repair_guess(g, nlp.spec, tau)
        w0 = np.zeros(m.nw)
        if m.x_idx.size:
            w0[m.x_idx] = g.X(m.x_tau)
        if m.u_idx.size:
            w0[m.u_idx] = g.U(m.u_tau)
        w0[m.tf_idx] = g.tf
        if guess is None:
            nlp.default_start = (key, w0.copy())
            return w0, {}
        return w0, self._other_mesh_duals(nlp, guess)

    def _solve_built(self, nlp: NLP, guess, build_time: float) -> Solution:
        from .diagnostics import make_solution
        from .guard import check_start

        lbx, ubx, lbg, ubg = self._numbers(nlp)
        w0, duals = self._start(nlp, guess)
        pv = self._p_value()
        error = None
        t0 = time.perf_counter()
        guarded = check_start(nlp, w0, pv, (lbx, ubx))
        try:
            if guarded is not None:  # NaN or inf at the start point: no solver is started
                res, stats = guarded
            else:
                res, stats = nlp.call(dict(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=pv,
                                           **duals), warm=bool(duals))
        except RuntimeError as exc:
            msg = str(exc)
            if is_option_error(msg):
                raise OptionError(f"the solver rejected an option: {msg.splitlines()[-1]}") from None
            res, stats, error = None, {}, msg
        solve_time = time.perf_counter() - t0
        nlp.n_solves += 1
        return make_solution(self, nlp, res, stats, error, w0, (lbx, ubx, lbg, ubg), pv,
                             solve_time, build_time)
