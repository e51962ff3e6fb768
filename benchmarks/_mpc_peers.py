"""The P3 MPC of benchmarks/mpc.py written with other tools: plain Opti, rockit, do-mpc.

Each is a policy ``step(x, w) -> (u, ok)`` on the plant state ``x`` (6,) and the wind ``w``
(2,) measured there (a parameter of each tool's problem, held over the horizon), solving
the same problem as
`ocpkit.bench.mpc_reference.p3_mpc_ocp`: N = 20 RK4 steps of 0.1 s, the same cost, thrust
bounds and tightened obstacle margin, not imposed on the measured state (rockit:
``include_first=False``), except by do-mpc, which imposes its nonlinear constraints at the
first stage too: a plant state a little inside the tightened margin makes its step
infeasible (the failed steps of its row). Each warm-starts from its own last solution as
its documentation suggests. A missing package raises ImportError, which the script
reports as a skip.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from ocpkit.bench.mpc_reference import (
    MARGIN_TIGHTENING,
    MPC_HORIZON,
    MPC_N,
    MPC_Q,
    MPC_R,
    P3_GOAL,
    P3_MPC_GUESS,
)
from ocpkit.bench.reference import P3_OBSTACLE
from ocpkit.dynamics import PlanarQuadrotor

P = PlanarQuadrotor.DEFAULTS
HOVER = 0.5 * P["m"] * P["g"]
T_MAX = 0.75 * P["m"] * P["g"]
H = MPC_HORIZON / MPC_N
CX, CY, RADIUS = P3_OBSTACLE[0], P3_OBSTACLE[1], P3_OBSTACLE[2] + MARGIN_TIGHTENING
#: IPOPT's options in every plain Opti and rockit loop.
IPOPT_OPTIONS = {"print_level": 0, "sb": "yes", "tol": 1e-8}


def ode(x, u, w):
    """The quadrotor, ``x = (x, vx, y, vy, phi, om)``, in the wind ``w = (wx, wy)``."""
    T = u[0] + u[1]
    return ca.vertcat(
        x[1], (-T * ca.sin(x[4]) - P["Cd_v"] * x[1]) / P["m"] + w[0],
        x[3], (T * ca.cos(x[4]) - P["Cd_v"] * x[3]) / P["m"] - P["g"] + w[1],
        x[5], ((u[1] - u[0]) * P["l"] - P["Cd_phi"] * x[5]) / P["Iyy"])


def rk4(x, u, w, h=H):
    k1 = ode(x, u, w)
    k2 = ode(x + h / 2 * k1, u, w)
    k3 = ode(x + h / 2 * k2, u, w)
    k4 = ode(x + h * k3, u, w)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def stage_cost(x, u):
    e = x - ca.DM(P3_GOAL)
    du = u - HOVER
    return ca.bilin(ca.DM(MPC_Q), e) + ca.bilin(ca.DM(MPC_R), du)


def first_guess():
    t = np.linspace(0, MPC_HORIZON, MPC_N + 1)
    X = np.array([P3_MPC_GUESS["x"](ti) for ti in t]).T
    return X, np.full((2, MPC_N), HOVER)


def warm_step(opti: ca.Opti, last: Any, U: Any,
              cold_start: Callable[[], None]) -> tuple[np.ndarray, bool, Any]:
    """One re-plan of a plain Opti MPC whose parameters are set: started by `cold_start()`
    (which sets the initial values) the first time, else from `last`, the previous
    solution's primal and dual values. Returns ``(U[:, 0], solved, the solution to start
    the next re-plan from)`` (a failed solve: its debug value, and `last` kept).
    """
    if last is None:
        cold_start()
    else:
        opti.set_initial(last.value_variables())
        opti.set_initial(opti.lam_g, last.value(opti.lam_g))
    try:
        sol = opti.solve()
    except RuntimeError:
        return np.asarray(opti.debug.value(U[:, 0])).ravel(), False, last
    return np.asarray(sol.value(U[:, 0])).ravel(), True, sol


class OptiLoop:
    """casadi.Opti + IPOPT (expand), the last solution (primal and dual) as the next start."""

    name = "plain casadi.Opti + IPOPT (expand)"

    def __init__(self) -> None:
        opti = ca.Opti()
        X, U, x0 = opti.variable(6, MPC_N + 1), opti.variable(2, MPC_N), opti.parameter(6)
        w = opti.parameter(2)
        J = 0
        for k in range(MPC_N):
            opti.subject_to(X[:, k + 1] == rk4(X[:, k], U[:, k], w))
            # the Riemann sum that ocpkit's RK4 quadrature approximates
            J += H * stage_cost(X[:, k], U[:, k])
        opti.subject_to(X[:, 0] == x0)
        opti.subject_to(opti.bounded(0, U, T_MAX))
        opti.subject_to((X[0, 1:] - CX) ** 2 + (X[2, 1:] - CY) ** 2 >= RADIUS ** 2)
        opti.minimize(J)
        opti.solver("ipopt", {"expand": True, "print_time": False}, dict(IPOPT_OPTIONS))
        self.opti, self.X, self.U, self.x0, self.w = opti, X, U, x0, w
        self.reset()

    def reset(self) -> None:
        self._sol = None

    def step(self, x, w):
        opti = self.opti
        opti.set_value(self.x0, x)
        opti.set_value(self.w, w)

        def cold() -> None:
            X, U = first_guess()
            X[:, 0] = x
            opti.set_initial(self.X, X)
            opti.set_initial(self.U, U)

        u, ok, self._sol = warm_step(opti, self._sol, self.U, cold)
        return u, ok


class RockitLoop:
    """rockit 0.6: multiple shooting, RK4, the problem as one `to_function`, shifted warm start."""

    name = "rockit to_function + IPOPT"

    def __init__(self) -> None:
        from rockit import MultipleShooting, Ocp

        ocp = Ocp(T=MPC_HORIZON)
        x = ocp.state(6)
        u = ocp.control(2)
        x0 = ocp.parameter(6)
        w = ocp.parameter(2)
        ocp.set_der(x, ode(x, u, w))
        ocp.add_objective(ocp.integral(stage_cost(x, u)))
        ocp.subject_to(0 <= (u <= T_MAX))
        ocp.subject_to((x[0] - CX) ** 2 + (x[2] - CY) ** 2 >= RADIUS ** 2, include_first=False)
        ocp.subject_to(ocp.at_t0(x) == x0)
        ocp.method(MultipleShooting(N=MPC_N, M=1, intg="rk"))
        ocp.solver("ipopt", {"expand": True, "print_time": False, "ipopt": dict(IPOPT_OPTIONS)})
        ocp.set_value(x0, np.zeros(6))
        ocp.set_value(w, np.zeros(2))
        Xs, Us = ocp.sample(x, grid="control")[1], ocp.sample(u, grid="control-")[1]
        self.fn = ocp.to_function("rockit_mpc", [x0, w, Xs, Us], [Us[:, 0], Xs, Us])
        self.reset()

    def reset(self) -> None:
        self._X = self._U = None

    def step(self, x, w):
        if self._X is None:
            X, U = first_guess()
        else:  # shift one interval, hold the last
            X = np.hstack([self._X[:, 1:], self._X[:, -1:]])
            U = np.hstack([self._U[:, 1:], self._U[:, -1:]])
        X[:, 0] = x
        u0, X, U = self.fn(x, w, X, U)
        X, U = np.asarray(X), np.asarray(U)
        ok = bool(np.all(np.isfinite(X)))
        if ok:
            self._X, self._U = X, U
        return np.asarray(u0).ravel(), ok and self.fn.stats()["success"]


class DoMPCLoop:
    """do-mpc 5: a discrete model stepped by RK4, its MPC's own warm start (last solution)."""

    name = "do-mpc (discrete RK4) + IPOPT"

    def __init__(self) -> None:
        import do_mpc

        model = do_mpc.model.Model("discrete")
        xs = model.set_variable("_x", "x", (6, 1))
        us = model.set_variable("_u", "u", (2, 1))
        ws = model.set_variable("_tvp", "w", (2, 1))  # set at each step (tvp_fun)
        model.set_rhs("x", rk4(xs, us, ws))
        model.set_expression("dist2", (xs[0] - CX) ** 2 + (xs[2] - CY) ** 2)
        model.set_expression("cost", stage_cost(xs, us))
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = MPC_N
        mpc.settings.t_step = H
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                                    "ipopt.tol": 1e-8}
        mpc.set_objective(lterm=H * model.aux["cost"], mterm=ca.DM(0))
        mpc.bounds["lower", "_u", "u"] = np.zeros(2)
        mpc.bounds["upper", "_u", "u"] = np.full(2, T_MAX)
        mpc.set_nl_cons("obstacle", RADIUS ** 2 - model.aux["dist2"], ub=0.0)
        tvp = mpc.get_tvp_template()
        self._wind = np.zeros(2)

        def tvp_fun(t_now):
            tvp["_tvp", :, "w"] = self._wind.reshape(-1, 1)
            return tvp

        mpc.set_tvp_fun(tvp_fun)
        mpc.setup()
        self.mpc = mpc
        self.reset()

    def reset(self) -> None:
        self._started = False

    def step(self, x, w):
        mpc = self.mpc
        self._wind[:] = w
        if not self._started:
            mpc.x0 = np.asarray(x).reshape(-1, 1)
            mpc.set_initial_guess()
            self._started = True
        u = mpc.make_step(np.asarray(x).reshape(-1, 1))
        return np.asarray(u).ravel(), bool(mpc.solver_stats["success"])
