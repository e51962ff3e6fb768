"""`Model`: a continuous-time system with named states, controls, parameters and disturbances.

A model owns one SX `casadi.Function` ``f(x, u, p, d) -> xdot`` built once from the user's
``ode``; everything else (evaluation, linearization, discretization, rollouts, transcriptions)
calls that function.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import (
    as_vector, call_user, check_bounds_pair, check_int, check_name, check_positive,
)
from ..errors import DimensionError, OCPDefinitionError

__all__ = ["Model", "Named"]


class Named:
    """A read-only view of a vector whose entries are addressed by name.

    ``view["vx"]`` returns the entry (a CasADi expression or a float); ``view.vector`` the
    whole vector.

    Parameters
    ----------
    vector : casadi.SX, casadi.MX or array_like, shape (n,)
    names : sequence of str, length n
    what : str
        What the entries are ("state", "control", ...), for error messages.
    """

    __slots__ = ("vector", "names", "_what", "_index")

    def __init__(self, vector: Any, names: Sequence[str], what: str = "entry") -> None:
        self.vector = vector
        self.names = tuple(names)
        self._what = what
        self._index = {n: i for i, n in enumerate(self.names)}

    def __getitem__(self, name: str) -> Any:
        i = self._index.get(name) if isinstance(name, str) else None
        if i is None:
            check_name(name, self.names, self._what)
        return self.vector[i]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self):
        return iter(self.names)

    def __repr__(self) -> str:
        return f"Named({self._what}s={list(self.names)})"


def _check_names(names: Sequence[str], what: str) -> tuple[str, ...]:
    if isinstance(names, str):
        raise OCPDefinitionError(f"`{what}` must be a list of names, got the string {names!r}")
    names = tuple(names)
    for n in names:
        if not isinstance(n, str) or not n.isidentifier():
            raise OCPDefinitionError(f"`{what}` entries must be identifiers, got {n!r}")
    if len(set(names)) != len(names):
        raise OCPDefinitionError(f"`{what}` has duplicate names: {list(names)}")
    return names


def _check_disjoint(*groups: tuple[str, ...]) -> None:
    seen: dict[str, str] = {}
    for what, names in zip(("states", "controls", "params", "disturbances"), groups):
        for n in names:
            if n in seen:
                raise OCPDefinitionError(
                    f"the name {n!r} is in both `{seen[n]}` and `{what}`: names must be unique"
                )
            seen[n] = what


def _mx_column(out: Any, nx: int) -> ca.MX:
    """What an ode returned on MX symbols, as an MX column (nx, 1), or an error naming `ode`."""
    if out is None:
        raise OCPDefinitionError(
            f"`ode` returned None: it must return the state derivative, shape ({nx},)")
    if isinstance(out, (list, tuple)):
        out = ca.vertcat(*out)
    if not isinstance(out, (ca.SX, ca.MX, ca.DM)):
        try:
            out = ca.DM(np.asarray(out, dtype=float))
        except (TypeError, ValueError):
            raise OCPDefinitionError(
                f"`ode` must return a casadi expression or a list of them, got "
                f"{type(out).__name__}") from None
    if out.shape == (1, nx) and nx != 1:
        out = out.T
    if out.shape != (nx, 1):
        raise DimensionError(
            f"`ode` must return {nx} derivatives (one per state), got shape {out.shape}")
    return ca.MX(out)


def check_ode_output(out: Any, nx: int, symbols: list) -> ca.SX:
    """What an ``ode`` returned, as an SX column (nx, 1), or an error naming `ode`.

    Rejected: None or non-numeric values, a wrong length, MX expressions, symbols that
    are not the model's (``x``, ``u``, ``p``, ``d`` in `symbols`), relations
    (``u > 0``) and constant NaN or inf entries.
    """
    if out is None:
        raise OCPDefinitionError(
            "`ode` returned None: it must return the state derivative, shape "
            f"({nx},) (did the function forget `return`?)"
        )
    if isinstance(out, (list, tuple)):
        items = list(out)
        for i, item in enumerate(items):
            if not isinstance(item, (ca.SX, ca.DM, int, float, np.floating, np.integer)) or (
                isinstance(item, (ca.SX, ca.DM)) and item.numel() != 1
            ):
                if isinstance(item, ca.MX):
                    raise OCPDefinitionError(
                        "`ode` must be built from the given SX views (x, u, p), "
                        f"got an MX expression in entry {i}"
                    )
                raise OCPDefinitionError(
                    f"`ode` entry {i} must be a scalar expression, got {type(item).__name__} "
                    f"{item!r}"
                )
        out = ca.vertcat(*[ca.SX(float(v)) if not isinstance(v, (ca.SX, ca.DM)) else ca.SX(v)
                           for v in items]) if items else ca.SX(0, 1)
    if isinstance(out, ca.MX):
        raise OCPDefinitionError("`ode` must be built from the given SX views (x, u, p), "
                                 "got an MX expression")
    if not isinstance(out, (ca.SX, ca.DM)):
        try:
            out = ca.DM(np.asarray(out, dtype=float))
        except (TypeError, ValueError, NotImplementedError, RuntimeError):
            raise OCPDefinitionError(
                f"`ode` must return a casadi expression or a list of them, got "
                f"{type(out).__name__} {out!r}"
            ) from None
    out = ca.SX(out)
    if out.shape != (nx, 1):
        if out.shape == (1, nx):
            out = out.T
        else:
            raise DimensionError(
                f"`ode` must return {nx} derivatives (one per state), got shape {out.shape}"
            )
    relations = (ca.OP_LE, ca.OP_LT, ca.OP_EQ, ca.OP_NE, ca.OP_NOT, ca.OP_AND, ca.OP_OR)
    for i in range(nx):
        e = out[i]
        if any(e.is_op(op) for op in relations):
            raise OCPDefinitionError(
                f"`ode` entry {i} is a relation ({e}), not a derivative; use casadi.if_else "
                "for a switch"
            )
        if e.is_constant() and not np.isfinite(float(ca.DM(e))):
            raise OCPDefinitionError(f"`ode` entry {i} is the constant {float(ca.DM(e))}")
    free = [str(v) for v in ca.symvar(out)
            if not any(ca.depends_on(v, s) for s in symbols if s.numel())]
    if free:
        raise OCPDefinitionError(
            f"`ode` uses symbols that are not the model's states, controls, parameters or "
            f"disturbances: {free} (declare a parameter in `params`)"
        )
    return out


class Model:
    """A continuous-time model ``xdot = f(x, u, p, d)`` with named entries.

    Parameters
    ----------
    states : sequence of str, length nx
        State names, in the order of the state vector.
    controls : sequence of str, length nu
        Control names.
    ode : callable
        ``ode(x, u, p)`` (or ``ode(x, u, p, d)`` when `disturbances` are given) returning
        the state derivative, shape (nx,): a ``casadi.vertcat`` or a list of expressions.
        ``x``, ``u``, ``p`` and ``d`` are `Named` views: ``x["vx"]``, ``p["m"]``.
    params : mapping of str to float, optional
        Parameter names and their default values.
    disturbances : sequence of str, optional
        Names of exogenous inputs (wind, say); zero unless given.
    control_bounds : mapping of str to (float, float), optional
        Default bounds of controls, used by `OCP` and by saturating controllers.
    state_bounds : mapping of str to (float, float), optional
        Default bounds of states.
    name : str, optional
        A name for the model, used in CasADi function names and reports.
    algebraics : sequence of str, optional
        Names of algebraic states ``z`` of a semi-explicit index-1 DAE; ``ode`` and ``alg``
        read them from the state view (``x["z"]``).
    alg : callable, optional
        ``alg(x, u, p)`` (or with ``d``) returning the algebraic residual, shape (nz,):
        ``0 = alg(x, z, u, p)``. Required with `algebraics`.

    Attributes
    ----------
    nx, nu, np, nd, nz : int
        Numbers of states, controls, parameters, disturbances and algebraic states.
    f : casadi.Function
        ``f(x, u, p, d) -> xdot``: an SX function for an ODE (an ``ode`` that builds MX is
        expanded to SX where CasADi can, else kept MX: `is_mx`); for a DAE an MX function
        whose algebraic states are solved by Newton's method (``casadi.rootfinder``), so
        that evaluation, linearization (by the implicit function theorem) and rollouts
        see the reduced ODE.
    f_z, g : casadi.Function
        For a DAE: ``f_z(x, z, u, p, d) -> xdot`` and ``g(x, z, u, p, d) -> residual``.
    """

    def __init__(
        self,
        states: Sequence[str],
        controls: Sequence[str],
        ode: Callable[..., Any],
        params: Mapping[str, float] | None = None,
        *,
        disturbances: Sequence[str] = (),
        control_bounds: Mapping[str, tuple[float, float]] | None = None,
        state_bounds: Mapping[str, tuple[float, float]] | None = None,
        name: str = "model",
        algebraics: Sequence[str] = (),
        alg: Callable[..., Any] | None = None,
    ) -> None:
        self.state_names = _check_names(states, "states")
        if not self.state_names:
            raise OCPDefinitionError("`states` must name at least one state, got none")
        self.algebraic_names = _check_names(algebraics, "algebraics")
        clash = set(self.algebraic_names) & set(self.state_names)
        if clash:
            raise OCPDefinitionError(f"`algebraics` {sorted(clash)} are also states")
        if self.algebraic_names and not callable(alg):
            raise OCPDefinitionError("`alg` must be a function giving the algebraic residual "
                                     f"(one per algebraic state), got {alg!r}")
        if alg is not None and not self.algebraic_names:
            raise OCPDefinitionError("`alg` needs `algebraics`: the names of the algebraic states")
        self._alg = alg
        self.control_names = _check_names(controls, "controls")
        if params is not None and not isinstance(params, Mapping):
            raise OCPDefinitionError(
                f"`params` must be a mapping of names to values, got {type(params).__name__}"
            )
        params = dict(params or {})
        self.param_names = _check_names(list(params), "params")
        self.disturbance_names = _check_names(disturbances, "disturbances")
        _check_disjoint(self.state_names, self.control_names, self.param_names,
                        self.disturbance_names)
        if not callable(ode):
            raise OCPDefinitionError(f"`ode` must be callable, got {type(ode).__name__}")
        if not str(name).isidentifier():
            raise OCPDefinitionError(f"`name` must be an identifier, got {name!r}")
        self.name = str(name)
        self._ode = ode
        self.param_values = np.array(
            [float(as_vector(params[k], 1, f"params[{k!r}]")[0]) for k in self.param_names]
        )
        self.control_bounds = self._check_bounds(control_bounds, self.control_names, "control")
        self.state_bounds = self._check_bounds(state_bounds, self.state_names, "state")
        self._build()

    # -- construction -------------------------------------------------------------------
    @staticmethod
    def _check_bounds(
        bounds: Mapping[str, tuple[float, float]] | None, names: Sequence[str], what: str
    ) -> dict[str, tuple[float, float]]:
        out: dict[str, tuple[float, float]] = {}
        if bounds is not None and not isinstance(bounds, Mapping):
            raise OCPDefinitionError(
                f"`{what}_bounds` must be a mapping of {what} names to (lower, upper), "
                f"got {type(bounds).__name__}"
            )
        for key, pair in dict(bounds or {}).items():
            check_name(key, names, what)
            if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
                raise OCPDefinitionError(
                    f"`{what}_bounds[{key!r}]` must be a pair (lower, upper), got {pair!r}"
                )
            out[key] = check_bounds_pair(pair[0], pair[1], f"{what}_bounds[{key!r}]",
                                         words=("lower", "upper"))
        return out

    def _build(self) -> None:
        if self.nz:
            from .dae import build_dae

            build_dae(self, Named)
            return
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        p = ca.SX.sym("p", self.np)
        d = ca.SX.sym("d", self.nd)
        try:  # a plain call first: does the ode have an SX form?
            raw = self._ode(*self._views(x, u, p, d))
            sx = not (isinstance(raw, ca.MX) or (isinstance(raw, (list, tuple))
                                                 and any(isinstance(e, ca.MX) for e in raw)))
        except (RuntimeError, NotImplementedError, TypeError):
            sx = False  # an ode that builds MX (a linear solver plugin, an external function)
        if not sx:  # (a wrong signature is named by the checked call `build_mx` makes)
            from .mx import build_mx

            build_mx(self)
            return
        xdot = self._call_ode(x, u, p, d)
        self.f = ca.Function(
            f"{self.name}_ode", [x, u, p, d], [xdot], ["x", "u", "p", "d"], ["xdot"]
        )
        self._jac = ca.Function(
            f"{self.name}_jac",
            [x, u, p, d],
            [ca.jacobian(xdot, x), ca.jacobian(xdot, u)],
            ["x", "u", "p", "d"],
            ["A", "B"],
        )

    def _views(self, x: Any, u: Any, p: Any, d: Any) -> tuple:
        views = [
            Named(x, self.state_names, "state"),
            Named(u, self.control_names, "control"),
            Named(p, self.param_names, "parameter"),
        ]
        if self.nd:
            views.append(Named(d, self.disturbance_names, "disturbance"))
        return tuple(views)

    def _call_ode(self, x: Any, u: Any, p: Any, d: Any) -> Any:
        sig = "(x, u, p, d)" if self.nd else "(x, u, p)"
        out = call_user(self._ode, self._views(x, u, p, d), "ode", sig)
        if isinstance(x, ca.MX):  # `build_mx`: an ode with no SX form
            return _mx_column(out, self.nx)
        return check_ode_output(out, self.nx, [x, u, p, d])

    # -- sizes and names ------------------------------------------------------------------
    @property
    def nx(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def is_mx(self) -> bool:
        """Whether `f` is an MX function (transcriptions then assemble in MX)."""
        return not self.f.is_a("SXFunction")

    @property
    def nz(self) -> int:
        """Number of algebraic states (0 for an ODE)."""
        return len(getattr(self, "algebraic_names", ()))

    @property
    def nu(self) -> int:
        """Number of controls."""
        return len(self.control_names)

    @property
    def np(self) -> int:
        """Number of parameters."""
        return len(self.param_names)

    @property
    def nd(self) -> int:
        """Number of disturbance inputs."""
        return len(self.disturbance_names)

    @property
    def params(self) -> dict[str, float]:
        """Parameter values by name (a copy)."""
        return dict(zip(self.param_names, self.param_values.tolist()))

    def state_index(self, name: str) -> int:
        """Index of state `name` in the state vector."""
        return check_name(name, self.state_names, "state")

    def control_index(self, name: str) -> int:
        """Index of control `name` in the control vector."""
        return check_name(name, self.control_names, "control")

    def control_bounds_arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Default control bounds as arrays ``(lower, upper)``, shape (nu,) each; +-inf if unset."""
        lo = np.full(self.nu, -np.inf)
        hi = np.full(self.nu, np.inf)
        for k, (a, b) in self.control_bounds.items():
            i = self.control_index(k)
            lo[i], hi[i] = a, b
        return lo, hi

    def signature(self) -> tuple:
        """Names that identify the model's interface, for checking that plans fit."""
        return (self.name, self.state_names, self.control_names)

    # -- evaluation -----------------------------------------------------------------------
    def _pd(self, p: ArrayLike | Mapping[str, float] | None, d: ArrayLike | None):
        if p is None:
            p = self.param_values
        elif isinstance(p, Mapping):
            base = self.params
            for k, v in p.items():
                check_name(k, self.param_names, "parameter")
                base[k] = v
            p = np.array([base[k] for k in self.param_names], dtype=float)
        if d is None:
            d = np.zeros(self.nd)
        return p, d

    def ode(
        self,
        x: ArrayLike | ca.SX | ca.MX,
        u: ArrayLike | ca.SX | ca.MX,
        p: ArrayLike | Mapping[str, float] | None = None,
        d: ArrayLike | None = None,
    ) -> Any:
        """Evaluate ``xdot = f(x, u, p, d)``.

        Parameters
        ----------
        x : array_like, shape (nx,), or a CasADi symbol
        u : array_like, shape (nu,), or a CasADi symbol
        p : array_like, shape (np,), or mapping, optional
            Parameter values; the model's defaults when omitted (a mapping overrides some).
        d : array_like, shape (nd,), optional
            Disturbance; zero when omitted.

        Returns
        -------
        xdot : ndarray, shape (nx,), for numeric input; a CasADi expression otherwise.
        """
        p, d = self._pd(p, d)
        if any(isinstance(a, (ca.SX, ca.MX)) for a in (x, u, p, d)):
            return self.f(x, u, p, d)
        x = as_vector(x, self.nx, "x")
        u = as_vector(u, self.nu, "u")
        p = as_vector(p, self.np, "p")
        d = as_vector(d, self.nd, "d")
        return np.asarray(self.f(x, u, p, d)).reshape(-1)

    __call__ = ode

    def linearize(
        self,
        x: ArrayLike,
        u: ArrayLike,
        p: ArrayLike | Mapping[str, float] | None = None,
        d: ArrayLike | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Jacobians of the dynamics at ``(x, u)`` by automatic differentiation.

        Parameters
        ----------
        x : array_like, shape (nx,)
        u : array_like, shape (nu,)
        p : array_like, shape (np,), or mapping, optional
        d : array_like, shape (nd,), optional

        Returns
        -------
        A : ndarray, shape (nx, nx)
            ``df/dx``.
        B : ndarray, shape (nx, nu)
            ``df/du``.
        """
        p, d = self._pd(p, d)
        x = as_vector(x, self.nx, "x")
        u = as_vector(u, self.nu, "u")
        p = as_vector(p, self.np, "p")
        d = as_vector(d, self.nd, "d")
        A, B = self._jac(x, u, p, d)
        return np.array(A, dtype=float).reshape(self.nx, self.nx), np.array(
            B, dtype=float
        ).reshape(self.nx, self.nu)

    # -- discretization -------------------------------------------------------------------
    def step_function(self, method: str = "euler", substeps: int = 1) -> ca.Function:
        """One integration step as an SX function ``F(x, u, h, p, d) -> x_next``.

        The step length ``h`` is an input, so a free final time can be symbolic.

        Parameters
        ----------
        method : {"euler", "rk4"}
        substeps : int
            Number of equal substeps of length ``h / substeps``.
        """
        from .discretization import step_function

        return step_function(self, method, substeps)

    def discretize(self, dt: float, method: str = "euler", substeps: int = 1) -> ca.Function:
        """The discrete-time map ``F(x, u) -> x_next`` over a step `dt`.

        Parameters are the model's values and disturbances zero; for symbolic step length,
        parameters or disturbances use `step_function`.

        Parameters
        ----------
        dt : float
            Step length, > 0.
        method : {"euler", "rk4"}
        substeps : int, optional
            Substeps per step (>= 1).

        Returns
        -------
        casadi.Function
            ``F(x, u) -> x_next`` with x of shape (nx,) and u of shape (nu,).
        """
        dt = check_positive(dt, "dt")
        check_int(substeps, "substeps")
        step = self.step_function(method, substeps)
        sym = ca.SX if self.f.is_a("SXFunction") else ca.MX
        x = sym.sym("x", self.nx)
        u = sym.sym("u", self.nu)
        xn = step(x, u, dt, ca.DM(self.param_values), ca.DM.zeros(self.nd))
        return ca.Function(
            f"{self.name}_{method}", [x, u], [xn], ["x", "u"], ["x_next"]
        )

    # -- copies ---------------------------------------------------------------------------
    def with_params(self, **params: float) -> "Model":
        """A copy of the model with other parameter values.

        Parameters
        ----------
        **params : float
            New values by parameter name; the others keep theirs.
        """
        new = copy.copy(self)
        values = self.params
        for k, v in params.items():
            check_name(k, self.param_names, "parameter")
            values[k] = float(as_vector(v, 1, k)[0])
        new.param_values = np.array([values[k] for k in self.param_names])
        return new

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(states={list(self.state_names)}, "
            f"controls={list(self.control_names)}, params={self.params})"
        )
