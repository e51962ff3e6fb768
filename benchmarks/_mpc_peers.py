"""The P3 MPC of benchmarks/mpc.py written with other tools: plain Opti, rockit, do-mpc.

Each is a policy ``step(xa) -> (u, ok)`` on the wind-aware state ``xa`` (8,) (the plant
state and the wind measured there) solving the same problem as
`ocpkit.bench.mpc_reference.p3_mpc_ocp`: N = 20 RK4 steps of 0.1 s, the same cost, thrust
bounds and tightened obstacle margin, not imposed on the measured state (rockit:
``include_first=False``), except by do-mpc, which imposes its nonlinear constraints at the
first stage too: a plant state a little inside the tightened margin makes its step
infeasible (the failed steps of its row). Each warm-starts from its own last solution as
its documentation suggests. A missing package raises ImportError, which the script
reports as a skip.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ocpkit.bench.mpc_reference import (MARGIN_TIGHTENING, MPC_HORIZON, MPC_N, MPC_Q, MPC_R,
                                        P3_GOAL, P3_MPC_GUESS)
from ocpkit.bench.reference import P3_OBSTACLE
from ocpkit.dynamics import PlanarQuadrotor

P = PlanarQuadrotor.DEFAULTS
HOVER = 0.5 * P["m"] * P["g"]
T_MAX = 0.75 * P["m"] * P["g"]
H = MPC_HORIZON / MPC_N
CX, CY, RADIUS = P3_OBSTACLE[0], P3_OBSTACLE[1], P3_OBSTACLE[2] + MARGIN_TIGHTENING
_IPOPT = {"print_level": 0, "sb": "yes", "tol": 1e-8}


def ode(x, u):
    """The wind-aware quadrotor, ``x = (x, vx, y, vy, phi, om, wx, wy)``."""
    T = u[0] + u[1]
    return ca.vertcat(
        x[1], (-T * ca.sin(x[4]) - P["Cd_v"] * x[1]) / P["m"] + x[6],
        x[3], (T * ca.cos(x[4]) - P["Cd_v"] * x[3]) / P["m"] - P["g"] + x[7],
        x[5], ((u[1] - u[0]) * P["l"] - P["Cd_phi"] * x[5]) / P["Iyy"], 0, 0)


def rk4(x, u, h=H):
    k1 = ode(x, u)
    k2 = ode(x + h / 2 * k1, u)
    k3 = ode(x + h / 2 * k2, u)
    k4 = ode(x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def stage_cost(x, u):
    e = x[:6] - ca.DM(P3_GOAL)
    du = u - HOVER
    return ca.bilin(ca.DM(MPC_Q), e) + ca.bilin(ca.DM(MPC_R), du)


def first_guess(xa):
    t = np.linspace(0, MPC_HORIZON, MPC_N + 1)
    X = np.array([P3_MPC_GUESS["x"](ti) for ti in t]).T
    X[6:, :] = np.reshape(xa[6:], (2, 1))
    return X, np.full((2, MPC_N), HOVER)


class OptiLoop:
    """casadi.Opti + IPOPT (expand), the last solution (primal and dual) as the next start."""

    name = "plain casadi.Opti + IPOPT (expand)"

    def __init__(self) -> None:
        opti = ca.Opti()
        X, U, x0 = opti.variable(8, MPC_N + 1), opti.variable(2, MPC_N), opti.parameter(8)
        J = 0
        for k in range(MPC_N):
            opti.subject_to(X[:, k + 1] == rk4(X[:, k], U[:, k]))
            J += H * stage_cost(X[:, k], U[:, k])  # the Riemann sum ocpkit's RK4 quadrature approximates
        opti.subject_to(X[:, 0] == x0)
        opti.subject_to(opti.bounded(0, U, T_MAX))
        opti.subject_to((X[0, 1:] - CX) ** 2 + (X[2, 1:] - CY) ** 2 >= RADIUS ** 2)
        opti.minimize(J)
        opti.solver("ipopt", {"expand": True, "print_time": False}, dict(_IPOPT))
        self.opti, self.X, self.U, self.x0 = opti, X, U, x0
        self.reset()

    def reset(self) -> None:
        self._sol = None

    def step(self, xa):
        opti = self.opti
        opti.set_value(self.x0, xa)
        if self._sol is None:
            X, U = first_guess(xa)
            X[:, 0] = xa
            opti.set_initial(self.X, X)
            opti.set_initial(self.U, U)
        else:
            opti.set_initial(self._sol.value_variables())
            opti.set_initial(opti.lam_g, self._sol.value(opti.lam_g))
        try:
            sol = opti.solve()
        except RuntimeError:
            return np.asarray(opti.debug.value(self.U[:, 0])).ravel(), False
        self._sol = sol
        return np.asarray(sol.value(self.U[:, 0])).ravel(), True


class RockitLoop:
    """rockit 0.6: multiple shooting, RK4, the problem as one `to_function`, shifted warm start."""

    name = "rockit to_function + IPOPT"

    def __init__(self) -> None:
        from rockit import MultipleShooting, Ocp

        ocp = Ocp(T=MPC_HORIZON)
        x = ocp.state(8)
        u = ocp.control(2)
        x0 = ocp.parameter(8)
        ocp.set_der(x, ode(x, u))
        ocp.add_objective(ocp.integral(stage_cost(x, u)))
        ocp.subject_to(0 <= (u <= T_MAX))
        ocp.subject_to((x[0] - CX) ** 2 + (x[2] - CY) ** 2 >= RADIUS ** 2, include_first=False)
        ocp.subject_to(ocp.at_t0(x) == x0)
        ocp.method(MultipleShooting(N=MPC_N, M=1, intg="rk"))
        ocp.solver("ipopt", {"expand": True, "print_time": False, "ipopt": dict(_IPOPT)})
        ocp.set_value(x0, np.zeros(8))
        Xs, Us = ocp.sample(x, grid="control")[1], ocp.sample(u, grid="control-")[1]
        self.fn = ocp.to_function("rockit_mpc", [x0, Xs, Us], [Us[:, 0], Xs, Us])
        self.reset()

    def reset(self) -> None:
        self._X = self._U = None

    def step(self, xa):
        if self._X is None:
            X, U = first_guess(xa)
        else:  # shift one interval, hold the last
            X = np.hstack([self._X[:, 1:], self._X[:, -1:]])
            U = np.hstack([self._U[:, 1:], self._U[:, -1:]])
        X[:, 0] = xa
        u0, X, U = self.fn(xa, X, U)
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
        xs = model.set_variable("_x", "x", (8, 1))
        us = model.set_variable("_u", "u", (2, 1))
        model.set_rhs("x", rk4(xs, us))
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
        mpc.setup()
        self.mpc = mpc
        self.reset()

    def reset(self) -> None:
        self._started = False

    def step(self, xa):
        mpc = self.mpc
        if not self._started:
            mpc.x0 = np.asarray(xa).reshape(-1, 1)
            mpc.set_initial_guess()
            self._started = True
        u = mpc.make_step(np.asarray(xa).reshape(-1, 1))
        return np.asarray(u).ravel(), bool(mpc.solver_stats["success"])
