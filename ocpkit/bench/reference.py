"""The spec's reference problems P1 and P3 (plan) as OCPs, with the guesses that reach its optima.

Shared by the command line, the examples, the benchmarks and the problem library, so that
each states the problems once.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from ..dynamics import PlanarQuadrotor, Unicycle
from ..ocp import OCP, FreeTime

__all__ = ["p1_ocp", "p1_guess", "p3_ocp", "p3_guess", "p3_line_guess", "P1_START", "P1_GOAL",
           "P1_OBSTACLE",
           "P3_START", "P3_GOAL", "P3_OBSTACLE"]

P1_START = (0.0, 0.0, np.pi / 2)
P1_GOAL = (5.0, 5.0, np.pi / 2)
#: Centre x, centre y, radius of the obstacle, and the robot's radius.
P1_OBSTACLE = (2.5, 2.5, 0.3, 0.1)
P3_START = (0.0, 0.0, 5.0, 0.0, 0.0, 0.0)
P3_GOAL = (10.0, 0.0, 7.0, 0.0, 0.0, 0.0)
#: Centre x, centre y and the planning margin (1.5 m disk + 1.5 half-lengths).
P3_OBSTACLE = (5.0, 5.0, 3.0)


def p1_ocp(alpha: float = 1.0, *, horizon: Any = None, goal: Any = P1_GOAL) -> OCP:
    """P1: unicycle from (0, 0, pi/2) to (5, 5, pi/2), free tf, around an obstacle.

    ``J = int (alpha + v^2 + om^2) dt``, ``0.01 <= v <= 0.5``, ``|om| <= 1``, and the robot
    (radius 0.1) clears the obstacle (radius 0.3 at (2.5, 2.5)) at every node. ``alpha`` is
    a parameter: ``ocp.set_parameter("alpha", 10.0)`` re-solves without rebuilding.

    Parameters
    ----------
    alpha : float
        Weight of time in the running cost (the spec's 0.1, 1 and 10), a parameter of the OCP.
    horizon : float or FreeTime, optional
        Default ``FreeTime(guess=20.0)``, as the spec.
    goal : array_like, shape (3,), optional
        Final state (variants of the problem, infeasible ones for tests).
    """
    cx, cy, r, robot = P1_OBSTACLE
    ocp = OCP(Unicycle(), horizon=FreeTime(guess=20.0) if horizon is None else horizon)
    ocp.initial_state(P1_START)
    ocp.final_state(goal)
    ocp.bound_control("v", 0.01, 0.5)
    ocp.bound_control("om", -1.0, 1.0)
    a = ocp.parameter("alpha", alpha)
    ocp.minimize(running=lambda x, u: a + u["v"] ** 2 + u["om"] ** 2)
    ocp.subject_to_path(lambda x, u: (x["x"] - cx) ** 2 + (x["y"] - cy) ** 2 >= (r + robot) ** 2)
    return ocp


def _p1_state(t: float, tf: float, way: tuple[float, float]) -> list[float]:
    s = min(max(t / tf, 0.0), 1.0)
    start, goal, w = np.array(P1_START[:2]), np.array(P1_GOAL[:2]), np.array(way)
    xy = start + 2 * s * (w - start) if s <= 0.5 else w + (2 * s - 1) * (goal - w)
    return [float(xy[0]), float(xy[1]), P1_START[2]]


def p1_guess(side: str = "right", tf: float = 20.0) -> dict[str, Any]:
    """A P1 guess on two straight legs through a waypoint beside the obstacle.

    Parameters
    ----------
    side : {"right", "left"}
        "right" passes south-east of the obstacle (the published optimum), "left"
        north-west.
    tf : float
        Final-time guess (the spec's 20 s).
    """
    if side not in ("right", "left"):
        raise ValueError(f"`side` must be 'right' or 'left', got {side!r}")
    way = (3.5, 1.5) if side == "right" else (1.5, 3.5)
    return {"x": partial(_p1_state, tf=tf, way=way), "tf": tf}


def p3_ocp(weight: float | None = None) -> OCP:
    """P3's plan: planar quadrotor hover to hover over the obstacle, free tf.

    ``J = tf + w int ||u - u_hover||^2 dt``, thrusts in ``[0, 0.75 m g]``, and
    ``(x - 5)^2 + (y - 5)^2 >= 9`` at every node.

    Parameters
    ----------
    weight : float, optional
        When given, ``w`` is an OCP parameter named "weight" with this value (to re-solve
        after a change); otherwise ``w = 1``, the spec's problem.
    """
    model = PlanarQuadrotor()
    hover = model.hover_thrust
    cx, cy, r = P3_OBSTACLE
    ocp = OCP(model, horizon=FreeTime(guess=10.0))
    ocp.initial_state(P3_START)
    ocp.final_state(P3_GOAL)
    w = 1.0 if weight is None else ocp.parameter("weight", weight)
    ocp.minimize(running=lambda x, u: w * ((u["T1"] - hover) ** 2 + (u["T2"] - hover) ** 2),
                 terminal=lambda xf, tf: tf)
    ocp.subject_to_path(lambda x, u: (x["x"] - cx) ** 2 + (x["y"] - cy) ** 2 >= r**2)
    return ocp


def _p3_state(t: float, tf: float) -> list[float]:
    s = min(max(t / tf, 0.0), 1.0)
    bump = 1.5 * np.sin(np.pi * s ** (np.log(0.5) / np.log(0.35)))
    return [10.0 * s, 10.0 / tf, 5.0 + 2.0 * s + bump, 0.0, 0.0, 0.0]


def p3_guess(tf: float = 10.0) -> dict[str, Any]:
    """A P3 guess that reaches the spec's optimum (J = 11.172333) at N = 50, Euler.

    The plan has many local optima, one for each way the nodes straddle the obstacle (a
    multi-start at N = 50 Euler found eleven, J = 11.1687 to 12.07); from the spec's
    straight line IPOPT stops in another one than the homework's SLSQP did. This guess is
    the straight line lifted over the obstacle by a skewed bump (1.5 m, peak at 35 % of the
    way), hover thrust, tf = 10.
    """
    hover = PlanarQuadrotor().hover_thrust
    return {"tf": tf, "x": partial(_p3_state, tf=tf), "u": [hover, hover]}


def _p3_line(t: float, tf: float) -> list[float]:
    s = min(max(t / tf, 0.0), 1.0)
    return [a + s * (b - a) for a, b in zip(P3_START, P3_GOAL)]


def p3_line_guess(tf: float = 10.0) -> dict[str, Any]:
    """The spec's P3 guess: the straight line from start to goal, hover thrust, tf = 10.

    From it IPOPT stops in another local optimum than the homework's SLSQP (J = 11.572).
    """
    hover = PlanarQuadrotor().hover_thrust
    return {"tf": tf, "x": partial(_p3_line, tf=tf), "u": [hover, hover]}
