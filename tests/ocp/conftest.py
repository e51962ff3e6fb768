"""Fixtures for the OCP tests: reference problem P1 built through the public API."""

import numpy as np
import pytest

from ocpkit.dynamics import Unicycle
from ocpkit.ocp import OCP, FreeTime

START = np.array([0.0, 0.0, np.pi / 2])
GOAL = np.array([5.0, 5.0, np.pi / 2])


def build_p1(alpha: float = 1.0, horizon=None, goal=GOAL) -> OCP:
    """P1 of the spec: unicycle, free tf, obstacle of radius 0.3 + 0.1 at (2.5, 2.5)."""
    ocp = OCP(Unicycle(), horizon=FreeTime(guess=20.0) if horizon is None else horizon)
    ocp.initial_state(START)
    ocp.final_state(x=goal[0], y=goal[1], th=goal[2])
    ocp.bound_control("v", 0.01, 0.5)
    ocp.bound_control("om", -1.0, 1.0)
    a = ocp.parameter("alpha", alpha)
    ocp.minimize(running=lambda x, u: a + u["v"] ** 2 + u["om"] ** 2)
    ocp.subject_to_path(lambda x, u: (x["x"] - 2.5) ** 2 + (x["y"] - 2.5) ** 2 >= 0.4**2)
    return ocp


def bent_guess(side: str, N: int, tf: float = 20.0) -> dict:
    """States on a path bent through a waypoint right (south-east) or left of the obstacle."""
    way = np.array([3.5, 1.5]) if side == "right" else np.array([1.5, 3.5])
    s = np.linspace(0.0, 1.0, N + 1)
    a = np.clip(2 * s, 0, 1)[:, None]
    b = np.clip(2 * s - 1, 0, 1)[:, None]
    xy = (1 - a) * START[:2] + a * way + b * (GOAL[:2] - way)
    x = np.column_stack([xy, np.full(N + 1, np.pi / 2)])
    return {"x": x, "tf": tf}


@pytest.fixture
def p1():
    return build_p1()


def build_p3():
    """P3's plan: planar quadrotor from hover to hover over the obstacle, free tf."""
    from ocpkit.dynamics import PlanarQuadrotor

    model = PlanarQuadrotor()
    uh = model.hover_thrust
    ocp = OCP(model, horizon=FreeTime(guess=10.0))
    ocp.initial_state([0, 0, 5, 0, 0, 0])
    ocp.final_state([10, 0, 7, 0, 0, 0])
    ocp.minimize(running=lambda x, u: (u["T1"] - uh) ** 2 + (u["T2"] - uh) ** 2,
                 terminal=lambda xf, tf: tf)
    ocp.subject_to_path(lambda x, u: (x["x"] - 5) ** 2 + (x["y"] - 5) ** 2 >= 9.0)
    return ocp


def p3_line_guess():
    """The spec's guess: the straight line, hover thrust, tf = 10."""
    from ocpkit.dynamics import PlanarQuadrotor

    uh = PlanarQuadrotor().hover_thrust
    start, goal = np.array([0, 0, 5, 0, 0, 0.0]), np.array([10, 0, 7, 0, 0, 0.0])
    return {"x": lambda t: start + t / 10.0 * (goal - start), "u": [uh, uh], "tf": 10.0}
