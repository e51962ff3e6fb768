"""`Model`: a continuous-time system with named states, controls, parameters and disturbances.

A model owns one SX `casadi.Function` ``f(x, u, p, d) -> xdot`` built once from the user's
``ode``; everything else (evaluation, linearization, discretization, rollouts, transcriptions)
calls that function.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Self

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_vector, call_user, check_int, check_name, check_positive
from ..errors import OCPDefinitionError
from .checks import (  # noqa: F401  (the checks are also imported from here)
    _check_algebraics,
    _check_bounds,
    _check_disjoint,
    _check_names,
    _mx_column,
    check_ode_output,
)
from .named import Named

#: A float array (in the class body, `np` is the number of parameters).
_Floats = NDArray[np.float64]

__all__ = ["Model", "Named"]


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
        self.algebraic_names = _check_algebraics(algebraics, self.state_names, alg)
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
        self.control_bounds = _check_bounds(control_bounds, self.control_names, "control")
        self.state_bounds = _check_bounds(state_bounds, self.state_names, "state")
        self._build()

    # -- construction -------------------------------------------------------------------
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

    def control_bounds_arrays(self) -> tuple[_Floats, _Floats]:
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
    def _pd(self, p: ArrayLike | Mapping[str, float] | None,
            d: ArrayLike | None) -> tuple[ArrayLike, ArrayLike]:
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
            State.
        u : array_like, shape (nu,), or a CasADi symbol
            Control.
        p : array_like, shape (np,), or mapping, optional
            Parameter values; the model's defaults when omitted (a mapping overrides some).
        d : array_like, shape (nd,), optional
            Disturbance; zero when omitted.

        Returns
        -------
        xdot : ndarray, shape (nx,), for numeric input; a CasADi expression otherwise.
        """
        pv, dv = self._pd(p, d)
        if any(isinstance(a, (ca.SX, ca.MX)) for a in (x, u, pv, dv)):
            return self.f(x, u, pv, dv)
        args = (as_vector(x, self.nx, "x"), as_vector(u, self.nu, "u"),
                as_vector(pv, self.np, "p"), as_vector(dv, self.nd, "d"))
        return np.asarray(self.f(*args)).reshape(-1)

    __call__ = ode

    def linearize(
        self,
        x: ArrayLike,
        u: ArrayLike,
        p: ArrayLike | Mapping[str, float] | None = None,
        d: ArrayLike | None = None,
    ) -> tuple[_Floats, _Floats]:
        """Jacobians of the dynamics at ``(x, u)`` by automatic differentiation.

        Parameters
        ----------
        x : array_like, shape (nx,)
            State of the operating point.
        u : array_like, shape (nu,)
            Control of the operating point.
        p : array_like, shape (np,), or mapping, optional
            Parameter values; the model's defaults when omitted (a mapping overrides some).
        d : array_like, shape (nd,), optional
            Disturbance; zero when omitted.

        Returns
        -------
        A : ndarray, shape (nx, nx)
            ``df/dx``.
        B : ndarray, shape (nx, nu)
            ``df/du``.
        """
        pv, dv = self._pd(p, d)
        A, B = self._jac(as_vector(x, self.nx, "x"), as_vector(u, self.nu, "u"),
                         as_vector(pv, self.np, "p"), as_vector(dv, self.nd, "d"))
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
            The fixed-step integrator.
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
            The fixed-step integrator.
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
    def with_params(self, **params: float) -> Self:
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
