"""Users' problems for ``benchmarks/default_path.py``: textbook OCPs that are not in the
bench library, stated as a user would, with the default transcription a user would pick.

- ``P1``: the homework's unicycle around the obstacle (free time), `MultipleShooting(N=50)`.
- ``min-time car``: a cart with quadratic drag, from rest at 0 to rest at 1 in minimum
  time, |u| <= 1 (free time, bang-bang), `MultipleShooting(N=50)`.
- ``pendulum swing-up``: a damped, torque-limited pendulum from hanging (0) to upright
  (pi) in 5 s (|tau| <= 5), minimum control energy, `MultipleShooting(N=60)`.
- ``oscillator, |v| <= 0.5``: a harmonic oscillator brought from x = 1 to rest in 6 s,
  minimum control energy, the velocity bounded (a state constraint that becomes active),
  `DirectCollocation(N=50)`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca

from ocpkit.bench.reference import p1_ocp
from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting


def min_time_car() -> OCP:
    car = Model(["x", "v"], ["u"],
                lambda x, u, p: [x["v"], u["u"] - p["c"] * x["v"] * ca.fabs(x["v"])],
                params={"c": 0.5}, control_bounds={"u": (-1.0, 1.0)}, name="car")
    ocp = OCP(car, horizon=FreeTime(guess=2.0, lower=0.1, upper=10.0))
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(terminal=lambda xf, tf: tf)
    return ocp


def pendulum_swing_up() -> OCP:
    pend = Model(["th", "om"], ["tau"],
                 lambda x, u, p: [x["om"], -p["g"] * ca.sin(x["th"]) - p["b"] * x["om"] + u["tau"]],
                 params={"g": 9.81, "b": 0.1}, control_bounds={"tau": (-5.0, 5.0)},
                 name="pendulum")
    ocp = OCP(pend, horizon=5.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([ca.pi, 0.0])
    ocp.minimize(running=lambda x, u: u["tau"] ** 2)
    return ocp


def oscillator() -> OCP:
    osc = Model(["x", "v"], ["u"], lambda x, u, p: [x["v"], -x["x"] + u["u"]],
                state_bounds={"v": (-0.5, 0.5)}, name="oscillator")
    ocp = OCP(osc, horizon=6.0)
    ocp.initial_state([1.0, 0.0])
    ocp.final_state([0.0, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    return ocp


#: name -> (OCP factory, transcription factory)
USERS: dict[str, tuple[Callable[[], OCP], Callable[[], Any]]] = {
    "P1 (users)": (lambda: p1_ocp(1.0), lambda: MultipleShooting(N=50)),
    "min-time car": (min_time_car, lambda: MultipleShooting(N=50)),
    "pendulum swing-up": (pendulum_swing_up, lambda: MultipleShooting(N=60)),
    "oscillator, |v| <= 0.5": (oscillator, lambda: DirectCollocation(N=50)),
}
