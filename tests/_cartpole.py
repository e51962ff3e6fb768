"""A cart-pole swing-up written as a user would (tests of the verdict, the refinement, the
CLI): the cart at ``p`` [m] with speed ``v``, the pole at angle ``theta`` [rad] from hanging
down, force ``F`` [N] on the cart; 2 s from rest to upright 1 m further on.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP


def cartpole() -> Model:
    """Cart 1 kg, pole 0.3 kg on a massless rod of 0.5 m; states (p, theta, v, omega)."""

    def ode(x, u, p):
        th, om, F = x["theta"], x["omega"], u["F"]
        mc, mp, length, g = p["mc"], p["mp"], p["l"], 9.81
        s, c = ca.sin(th), ca.cos(th)
        den = mc + mp * s ** 2
        acc = (F + mp * s * (length * om ** 2 + g * c)) / den
        alpha = -(F * c + mp * length * om ** 2 * c * s + (mc + mp) * g * s) / (length * den)
        return ca.vertcat(x["v"], om, acc, alpha)

    return Model(states=["p", "theta", "v", "omega"], controls=["F"],
                 params={"mc": 1.0, "mp": 0.3, "l": 0.5}, ode=ode, name="cartpole")


def swing_up() -> OCP:
    """Minimum control effort ``int F^2 dt`` over 2 s, |F| <= 20 N, |p| <= 2 m."""
    ocp = OCP(cartpole(), horizon=2.0)
    ocp.initial_state([0.0, 0.0, 0.0, 0.0])
    ocp.final_state([1.0, np.pi, 0.0, 0.0])
    ocp.bound_control("F", -20.0, 20.0)
    ocp.bound_state("p", -2.0, 2.0)
    ocp.minimize(running=lambda x, u: u["F"] ** 2)
    return ocp
