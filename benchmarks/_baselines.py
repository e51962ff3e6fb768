"""Baseline implementations of reference problems P1 and P3 plan, written without ocpkit.

Each baseline is what a careful user would write by hand with one tool: the homework's
scipy SLSQP formulation, a plain ``casadi.Opti`` script on IPOPT (MX, or expanded to SX), a
plain Opti script on fatrop laid out stage by stage, and rockit. All share one problem
statement (:class:`Problem`), whose expressions are written once for either casadi or numpy.

A problem has the form: minimize ``c_tf * tf + h * sum_k L(x_k, u_k; p)`` with ``h = tf / N``
over states at nodes ``0..N`` and piecewise-constant controls, subject to forward-Euler
continuity, fixed start and goal states, control bounds, ``path(x_k) >= 0`` at every node
and ``tf >= tf_lower``. The guess is the homework's: states on the straight line, ``tf``
guess, constant controls.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any, Callable

import casadi as ca
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

__all__ = [
    "Problem", "Result", "P1", "P3", "solve_slsqp", "OptiIpopt", "OptiFatrop", "Rockit",
    "rockit_available",
]

_IPOPT_QUIET = {"print_level": 0, "sb": "yes"}


def _stack(m: ModuleType, rows: list) -> Any:
    return ca.vertcat(*rows) if m is ca else np.vstack(rows)


@dataclass(frozen=True)
class Problem:
    """A free-final-time problem with Euler dynamics (see the module docstring).

    ``ode(x, u, m)``, ``running(x, u, p, m)`` and ``path(x, m)`` take states ``x`` of shape
    ``(nx, K)`` and controls ``u`` of shape ``(nu, K)`` (casadi or numpy, rows indexed
    ``x[i, :]``) and ``m``, the module (``casadi`` or ``numpy``) that supplies ``sin``, ``cos``.
    They return ``(nx, K)``, ``(1, K)`` and ``(1, K)`` (or ``(K,)`` in numpy).
    """

    name: str
    nx: int
    nu: int
    x0: tuple[float, ...]
    xf: tuple[float, ...]
    u_lo: tuple[float, ...]
    u_hi: tuple[float, ...]
    u_guess: tuple[float, ...]
    tf_guess: float
    param: float
    tf_weight: float
    ode: Callable[..., Any]
    running: Callable[..., Any]
    path: Callable[..., Any]

    def straight_line(self, N: int) -> NDArray[np.float64]:
        """States on the straight line from start to goal, shape ``(nx, N + 1)``."""
        s = np.linspace(0.0, 1.0, N + 1)
        return np.outer(self.x0, 1 - s) + np.outer(self.xf, s)


def _unicycle_ode(x: Any, u: Any, m: ModuleType) -> Any:
    return _stack(m, [u[0, :] * m.cos(x[2, :]), u[0, :] * m.sin(x[2, :]), u[1, :]])


def _quad_ode(x: Any, u: Any, m: ModuleType) -> Any:
    g, mass, arm, iyy, cd_v, cd_phi = 9.807, 2.5, 1.0, 1.0, 0.25, 0.02255
    thrust = u[0, :] + u[1, :]
    return _stack(m, [
        x[1, :],
        (-thrust * m.sin(x[4, :]) - cd_v * x[1, :]) / mass,
        x[3, :],
        (thrust * m.cos(x[4, :]) - cd_v * x[3, :]) / mass - g,
        x[5, :],
        ((u[1, :] - u[0, :]) * arm - cd_phi * x[5, :]) / iyy,
    ])


_HOVER = 0.5 * 2.5 * 9.807

#: P1: unicycle around an obstacle; ``param`` is alpha (time weight in the running cost).
P1 = Problem(
    name="P1 unicycle", nx=3, nu=2, x0=(0.0, 0.0, np.pi / 2), xf=(5.0, 5.0, np.pi / 2),
    u_lo=(0.01, -1.0), u_hi=(0.5, 1.0), u_guess=(0.255, 0.0), tf_guess=20.0, param=1.0,
    tf_weight=0.0, ode=_unicycle_ode,
    running=lambda x, u, p, m: p + u[0, :] ** 2 + u[1, :] ** 2,
    path=lambda x, m: (x[0, :] - 2.5) ** 2 + (x[1, :] - 2.5) ** 2 - 0.4 ** 2,
)

#: P3 plan: planar quadrotor around an obstacle; ``param`` weighs the thrust deviation.
P3 = Problem(
    name="P3 quadrotor plan", nx=6, nu=2, x0=(0.0, 0.0, 5.0, 0.0, 0.0, 0.0),
    xf=(10.0, 0.0, 7.0, 0.0, 0.0, 0.0), u_lo=(0.0, 0.0), u_hi=(1.5 * _HOVER, 1.5 * _HOVER),
    u_guess=(_HOVER, _HOVER), tf_guess=10.0, param=1.0, tf_weight=1.0, ode=_quad_ode,
    running=lambda x, u, p, m: p * ((u[0, :] - _HOVER) ** 2 + (u[1, :] - _HOVER) ** 2),
    path=lambda x, m: (x[0, :] - 5.0) ** 2 + (x[2, :] - 5.0) ** 2 - 3.0 ** 2,
)


@dataclass(frozen=True)
class Result:
    """A baseline's solution: ``x`` shape ``(N + 1, nx)``, ``u`` shape ``(N, nu)``."""

    tf: float
    cost: float
    x: NDArray[np.float64]
    u: NDArray[np.float64]
    success: bool
    iterations: int | None


# --------------------------------------------------------------------------- SLSQP
def solve_slsqp(problem: Problem, N: int = 50, param: float | None = None,
                tf_lower: float = 1.0, maxiter: int = 500) -> Result:
    """The homework's formulation: scipy SLSQP, finite-difference gradients, Euler equalities.

    Decision vector ``z = [x_0..x_N, u_0..u_{N-1}, tf]``; no derivatives are given, so scipy
    differences the objective and every constraint. ``tf >= tf_lower`` (1 by default) keeps
    it from collapsing to ``tf = 0``. Pin BLAS to one thread: it is 20-50x slower otherwise.
    """
    p = problem.param if param is None else param
    nx, nu = problem.nx, problem.nu
    nX = nx * (N + 1)
    x0, xf = np.asarray(problem.x0), np.asarray(problem.xf)

    def unpack(z: NDArray[np.float64]) -> tuple[NDArray, NDArray, float]:
        X = z[:nX].reshape(N + 1, nx).T
        U = z[nX:-1].reshape(N, nu).T
        return X, U, z[-1]

    def cost(z: NDArray[np.float64]) -> float:
        X, U, tf = unpack(z)
        return problem.tf_weight * tf + tf / N * np.sum(problem.running(X[:, :-1], U, p, np))

    def dynamics(z: NDArray[np.float64]) -> NDArray[np.float64]:
        X, U, tf = unpack(z)
        gap = X[:, 1:] - X[:, :-1] - tf / N * problem.ode(X[:, :-1], U, np)
        return np.concatenate([gap.T.ravel(), X[:, 0] - x0, X[:, -1] - xf])

    def clearance(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.ravel(problem.path(unpack(z)[0], np))

    z0 = np.concatenate([problem.straight_line(N).T.ravel(), np.tile(problem.u_guess, N),
                         [problem.tf_guess]])
    bounds = [(None, None)] * nX + list(zip(problem.u_lo, problem.u_hi)) * N + [(tf_lower, None)]
    res = minimize(cost, z0, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": dynamics},
                                {"type": "ineq", "fun": clearance}],
                   options={"maxiter": maxiter})
    X, U, tf = unpack(res.x)
    return Result(float(tf), float(res.fun), X.T.copy(), U.T.copy(), bool(res.success),
                  int(res.nit))


# --------------------------------------------------------------------------- Opti
class _OptiBaseline:
    """Shared Opti plumbing: guess, re-solve, result extraction."""

    opti: ca.Opti
    X: Any
    U: Any
    tf: Any
    p: Any

    def solve_raw(self) -> Any:
        """Re-solve the built problem from the stored guess; return Opti's solution object."""
        return self.opti.solve_limited()

    def solve(self) -> Result:
        """Re-solve the built problem with ``opti.solve()`` from the stored guess."""
        return self.extract(self.solve_raw())

    def extract(self, sol: Any) -> Result:
        """The :class:`Result` of an Opti solution object."""
        stats = sol.stats()
        return Result(float(sol.value(self.tf)), float(sol.value(self.opti.f)),
                      np.atleast_2d(sol.value(self.X)).T.copy(),
                      np.atleast_2d(sol.value(self.U)).T.copy(),
                      bool(stats["success"]), int(stats["iter_count"]))

    def set_param(self, value: float) -> None:
        """Set the problem parameter (alpha for P1) for the next solve."""
        self.opti.set_value(self.p, value)


class OptiIpopt(_OptiBaseline):
    """Plain ``casadi.Opti`` + IPOPT: matrix variables, constraints vectorized over nodes.

    Parameters
    ----------
    problem : Problem
    N : int
        Number of intervals.
    expand : bool
        Pass ``expand=True`` to the solver (SX inside IPOPT) instead of evaluating MX.
    param : float, optional
        Parameter value (problem default).
    """

    def __init__(self, problem: Problem, N: int = 50, expand: bool = True,
                 param: float | None = None) -> None:
        opti = ca.Opti()
        X, U, tf = opti.variable(problem.nx, N + 1), opti.variable(problem.nu, N), opti.variable()
        p = opti.parameter()
        h = tf / N
        opti.subject_to(X[:, 1:] == X[:, :-1] + h * problem.ode(X[:, :-1], U, ca))
        opti.subject_to(X[:, 0] == ca.DM(problem.x0))
        opti.subject_to(X[:, -1] == ca.DM(problem.xf))
        opti.subject_to(opti.bounded(ca.repmat(ca.DM(problem.u_lo), 1, N), U,
                                     ca.repmat(ca.DM(problem.u_hi), 1, N)))
        opti.subject_to(problem.path(X, ca) >= 0)
        opti.subject_to(tf >= 0)
        opti.minimize(problem.tf_weight * tf + h * ca.sum2(problem.running(X[:, :-1], U, p, ca)))
        opti.set_value(p, problem.param if param is None else param)
        opti.set_initial(X, problem.straight_line(N))
        opti.set_initial(U, np.tile(np.reshape(problem.u_guess, (-1, 1)), (1, N)))
        opti.set_initial(tf, problem.tf_guess)
        opti.solver("ipopt", {"expand": expand, "print_time": False}, dict(_IPOPT_QUIET))
        self.opti, self.X, self.U, self.tf, self.p = opti, X, U, tf, p
        self._N, self._problem, self._function = N, problem, None

    def make_function(self) -> None:
        """Build ``opti.to_function`` (parameter and guesses in, solution out)."""
        self._function = self.opti.to_function(
            "solve", [self.p, self.X, self.U, self.tf],
            [self.X, self.U, self.tf, self.opti.f])

    def solve_function(self, param: float | None = None) -> Result:
        """Solve through the function of :meth:`make_function` from the straight-line guess."""
        if self._function is None:
            raise RuntimeError("call `make_function()` before `solve_function()`")
        pb, N = self._problem, self._N
        X, U, tf, f = self._function(
            pb.param if param is None else param, pb.straight_line(N),
            np.tile(np.reshape(pb.u_guess, (-1, 1)), (1, N)), pb.tf_guess)
        return Result(float(tf), float(f), np.array(X).T, np.array(U).T, True, None)


class OptiFatrop(_OptiBaseline):
    """Plain Opti + fatrop, stage-wise with the final time carried as a state.

    The layout fatrop's structure detection accepts: variables stage by stage (node k's
    states and its time state ``T_k``, then node k's controls), ``T_{k+1} = T_k`` so no
    variable couples all stages, and inside each stage the continuity constraints first, then
    initial, path and terminal constraints. Opti passes the constraints' ``equality`` flags
    itself (a plain ``nlpsol`` needs the ``equality`` option for ``structure_detection="auto"``).
    """

    def __init__(self, problem: Problem, N: int = 50, param: float | None = None) -> None:
        opti = ca.Opti()
        p = opti.parameter()
        xs, ts, us = [], [], []
        for k in range(N + 1):
            xs.append(opti.variable(problem.nx))
            ts.append(opti.variable())
            if k < N:
                us.append(opti.variable(problem.nu))
        cost = problem.tf_weight * ts[0]
        line = problem.straight_line(N)
        for k in range(N + 1):
            if k < N:
                h = ts[k] / N
                opti.subject_to(xs[k + 1] == xs[k] + h * problem.ode(xs[k], us[k], ca))
                opti.subject_to(ts[k + 1] == ts[k])
            if k == 0:
                opti.subject_to(xs[0] == ca.DM(problem.x0))
                opti.subject_to(ts[0] >= 0)
            if k < N:
                opti.subject_to(opti.bounded(ca.DM(problem.u_lo), us[k], ca.DM(problem.u_hi)))
                cost += h * problem.running(xs[k], us[k], p, ca)
                opti.set_initial(us[k], problem.u_guess)
            opti.subject_to(problem.path(xs[k], ca) >= 0)
            if k == N:
                opti.subject_to(xs[N] == ca.DM(problem.xf))
            opti.set_initial(xs[k], line[:, k])
            opti.set_initial(ts[k], problem.tf_guess)
        opti.minimize(cost)
        opti.set_value(p, problem.param if param is None else param)
        opti.solver("fatrop", {"structure_detection": "auto", "expand": True,
                               "print_time": False, "fatrop": {"print_level": 0}})
        self.opti, self.X, self.U, self.tf, self.p = (
            opti, ca.horzcat(*xs), ca.horzcat(*us), ts[0], p)


# --------------------------------------------------------------------------- rockit
def rockit_available() -> bool:
    """Whether rockit (``pip install rockit-meco``) can be imported."""
    try:
        import rockit  # noqa: F401
    except ImportError:
        return False
    return True


class Rockit:
    """rockit: ``MultipleShooting(N, intg="expl_euler")``, free time, IPOPT with expand.

    Constructing only states the problem; rockit transcribes at the first :meth:`solve`.
    """

    def __init__(self, problem: Problem, N: int = 50, param: float | None = None) -> None:
        import rockit

        ocp = rockit.Ocp(T=rockit.FreeTime(problem.tf_guess))
        x, u = ocp.state(problem.nx), ocp.control(problem.nu)
        p = ocp.parameter()
        ocp.set_value(p, problem.param if param is None else param)
        ocp.set_der(x, problem.ode(x, u, ca))
        ocp.subject_to(ocp.at_t0(x) == ca.DM(problem.x0))
        ocp.subject_to(ocp.at_tf(x) == ca.DM(problem.xf))
        for i in range(problem.nu):
            ocp.subject_to(problem.u_lo[i] <= (u[i] <= problem.u_hi[i]))
        ocp.subject_to(problem.path(x, ca) >= 0, include_last=True)
        ocp.subject_to(ocp.T >= 0)
        ocp.add_objective(problem.tf_weight * ocp.T + ocp.integral(problem.running(x, u, p, ca)))
        s = ocp.t / problem.tf_guess
        ocp.set_initial(x, ca.DM(problem.x0) * (1 - s) + ca.DM(problem.xf) * s)
        ocp.set_initial(u, ca.DM(problem.u_guess))
        ocp.solver("ipopt", {"expand": True, "print_time": False, "ipopt": dict(_IPOPT_QUIET)})
        ocp.method(rockit.MultipleShooting(N=N, intg="expl_euler"))
        self.ocp, self.x, self.u, self.p = ocp, x, u, p

    def solve_raw(self) -> Any:
        """Solve (transcribing first, on the first call); return rockit's solution object."""
        return self.ocp.solve_limited()

    def solve(self) -> Result:
        """Solve (transcribing first, on the first call) from the stored guess."""
        return self.extract(self.solve_raw())

    def extract(self, sol: Any) -> Result:
        """The :class:`Result` of a rockit solution (``sample`` costs ~30 ms a call)."""
        ocp = self.ocp
        _, x = sol.sample(self.x, grid="control")
        _, u = sol.sample(self.u, grid="control")
        stats = sol.stats
        return Result(float(sol.value(ocp.T)), float(sol.value(ocp.objective)),
                      np.asarray(x), np.asarray(u)[:-1], bool(stats["success"]),
                      int(stats["iter_count"]))

    def set_param(self, value: float) -> None:
        """Set the problem parameter for the next solve."""
        self.ocp.set_value(self.p, value)
