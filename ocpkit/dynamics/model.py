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

from .._validation import as_vector, check_int, check_name, check_positive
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
        params = dict(params or {})
        self.param_names = _check_names(list(params), "params")
        self.disturbance_names = _check_names(disturbances, "disturbances")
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
        for key, pair in dict(bounds or {}).items():
            check_name(key, names, what)
            try:
                lo, hi = (float(v) for v in pair)
            except (TypeError, ValueError):
                raise OCPDefinitionError(
                    f"`{what}_bounds[{key!r}]` must be a pair (lower, upper), got {pair!r}"
                ) from None
            if lo > hi:
                raise OCPDefinitionError(
                    f"`{what}_bounds[{key!r}]`: lower {lo} > upper {hi}"
                )
            out[key] = (lo, hi)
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
        try:
            xdot = self._call_ode(x, u, p, d)
            sx = isinstance(xdot, (ca.SX, ca.DM))
        except (RuntimeError, NotImplementedError, TypeError):
            sx = False  # an ode that builds MX (a linear solver plugin, an external function)
        if not sx:
            from .mx import build_mx

            build_mx(self)
            return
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

    def _call_ode(self, x: Any, u: Any, p: Any, d: Any) -> Any:
        views = [
            Named(x, self.state_names, "state"),
            Named(u, self.control_names, "control"),
            Named(p, self.param_names, "parameter"),
        ]
        if self.nd:
            views.append(Named(d, self.disturbance_names, "disturbance"))
        out = self._ode(*views)
        if isinstance(out, (list, tuple)):
            out = ca.vertcat(*out)
        if not isinstance(out, (ca.SX, ca.MX, ca.DM)):
            out = ca.DM(np.asarray(out, dtype=float))
        if out.shape != (self.nx, 1):
            raise DimensionError(
                f"`ode` must return {self.nx} derivatives (one per state), got shape {out.shape}"
            )
        return out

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
