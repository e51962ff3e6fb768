"""P3 as a model-predictive-control problem: regulate the quadrotor to (10, 7) around the obstacle.

The set-up of the MPC benchmarks (IPOPT, fatrop and SQP re-plans compared on one closed
loop) and of `examples/06_quadrotor_mpc.py`: N = 20 RK4 steps of 0.1 s (a 2 s horizon), cost
``(x - x_goal)' Q (x - x_goal) + (u - u_hover)' R (u - u_hover)`` with the homework's LQR
weights ``Q = 100 diag(1, .1, 1, .1, .1, .1)``, ``R = I`` (gradients near 1e3: badly scaled
for fatrop), thrusts in ``[0, 0.75 m g]`` and the obstacle margin, tightened by
`MARGIN_TIGHTENING` so that the plant, integrated finely between the nodes, keeps the 3 m
of the plan.

The homework's wind pushes a wind-blind MPC into states from which no 2 s plan clears the
obstacle (IPOPT: ``Infeasible_Problem_Detected`` at t = 1.0 s, and the plans cold from
there are infeasible too). The controller here therefore knows the wind where the vehicle
is: the model takes the wind acceleration as two parameters ``wx, wy``, which the OCP
declares (``ocp.parameter``, replacing the model's), and `WindAwareMPC` sets them to the
wind measured at the current position before each call (``mpc.set_parameter``: nothing is
rebuilt), held over the horizon.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..dynamics import Model, PlanarQuadrotor, WindField
from ..ocp import OCP, MultipleShooting
from .reference import P3_GOAL, P3_OBSTACLE, P3_START

__all__ = ["P3_START", "P3_GOAL", "MPC_Q", "MPC_R", "MPC_N", "MPC_HORIZON", "MARGIN_TIGHTENING",
           "P3_MPC_GUESS", "wind_aware_quadrotor", "p3_mpc_ocp", "p3_mpc", "WindAwareMPC",
           "run_p3_mpc"]

MPC_Q = 100.0 * np.diag([1.0, 0.1, 1.0, 0.1, 0.1, 0.1])
MPC_R = np.eye(2)
MPC_N = 20
MPC_HORIZON = 2.0
#: Added to the 3 m obstacle margin in the MPC's constraint (a plan holds it at the nodes
#: only; the plant between the nodes and in the wind).
MARGIN_TIGHTENING = 0.1
#: First guess of a run: down and round below the obstacle (the way gravity helps; the way
#: over the top, IPOPT's choice from the straight line, needs full thrust in this wind).
P3_MPC_GUESS = {"x": lambda t: [2.5 * t, 2.5, 5.0 - 1.5 * t, -1.5, 0.0, 0.0]}


def wind_aware_quadrotor() -> Model:
    """P3's planar quadrotor with the wind acceleration as two more parameters, ``wx, wy``.

    States ``(x, vx, y, vy, phi, om)``, controls ``(T1, T2)``, parameters those of
    `PlanarQuadrotor` and ``wx = wy = 0`` [m/s^2].
    """
    quad = PlanarQuadrotor()

    def ode(x, u, p):
        return PlanarQuadrotor._ode_expr(x, u, p, {"wx": p["wx"], "wy": p["wy"]})

    return Model(states=list(quad.state_names), controls=list(quad.control_names),
                 params={**quad.params, "wx": 0.0, "wy": 0.0}, ode=ode,
                 control_bounds=quad.control_bounds, name="planar_quadrotor_wind")


def p3_mpc_ocp(tightening: float = MARGIN_TIGHTENING,
               horizon: float = MPC_HORIZON) -> OCP:
    """The MPC's OCP on `wind_aware_quadrotor` (no initial state: the MPC measures it), with
    the wind as parameters ``wx, wy`` (zero until set).
    """
    model = wind_aware_quadrotor()
    hover = 0.5 * model.params["m"] * model.params["g"]
    goal = ca.DM(P3_GOAL)
    Q, R = ca.DM(MPC_Q), ca.DM(MPC_R)
    ocp = OCP(model, horizon=horizon)
    ocp.parameter("wx", 0.0)
    ocp.parameter("wy", 0.0)

    def running(x, u):
        e = ca.vertcat(*[x[n] for n in model.state_names]) - goal
        du = ca.vertcat(u["T1"] - hover, u["T2"] - hover)
        return ca.bilin(Q, e) + ca.bilin(R, du)

    ocp.minimize(running=running)
    cx, cy, r = P3_OBSTACLE
    ocp.subject_to_path(lambda x, u: (x["x"] - cx) ** 2 + (x["y"] - cy) ** 2
                        >= (r + tightening) ** 2)
    return ocp


class WindAwareMPC:
    """A stateful controller of the quadrotor: `mpc` fed the plant state, its wind
    parameters set to the wind measured where the vehicle is.

    Parameters
    ----------
    mpc : ocpkit.controllers.MPC
        On `p3_mpc_ocp`.
    wind : WindField
        Measured at the vehicle's position at each re-plan, held over the horizon.
    """

    vectorized = False

    def __init__(self, mpc: Any, wind: WindField) -> None:
        self.mpc, self.wind = mpc, wind

    def reset(self) -> None:
        """Reset the MPC (`MPC.reset`): no warm start, no held control, no records."""
        self.mpc.reset()

    def __call__(self, t: float, x: ArrayLike) -> NDArray[np.float64]:
        """The MPC's control at time `t` in state `x` (shape (nx,)), re-planned with the
        wind measured at the vehicle's position ``(x[0], x[2])``; shape (nu,).
        """
        x = np.asarray(x, dtype=float).reshape(-1)
        wx, wy = np.asarray(self.wind.wind(x[0], x[2]), dtype=float).reshape(-1)
        self.mpc.set_parameter("wx", wx)
        self.mpc.set_parameter("wy", wy)
        return self.mpc(t, x)


def p3_mpc(solver: str = "ipopt", solver_options: Mapping[str, Any] | None = None,
           wind: WindField | None = None, **kwargs: Any) -> WindAwareMPC:
    """A `WindAwareMPC` on P3 (MultipleShooting(N=20, rk4), `P3_MPC_GUESS` unless given)."""
    from ..controllers import MPC

    kwargs.setdefault("guess", P3_MPC_GUESS)
    mpc = MPC(p3_mpc_ocp(), MultipleShooting(N=MPC_N, integrator="rk4"), solver=solver,
              solver_options=solver_options, **kwargs)
    return WindAwareMPC(mpc, WindField.homework() if wind is None else wind)


def run_p3_mpc(controller: Any, steps: int = 1000, dt: float = 0.01, substeps: int = 1,
               wind: WindField | None = None):
    """Simulate the plain quadrotor from P3's start in the homework's wind under `controller`.

    The plant is RK4 with `steps` steps of `dt` (default 10 s at 0.01 s, ten plant steps per
    re-plan), the wind added after each step as the homework does.
    """
    from ..controllers import simulate

    wind = WindField.homework() if wind is None else wind
    return simulate(PlanarQuadrotor(), controller, P3_START, dt=dt, steps=steps, method="rk4",
                    substeps=substeps, disturbance=wind, disturbance_mode="after_step")
