"""Fixtures for the OCP tests: reference problem P1 built through the public API."""

import numpy as np
import pytest

from ocpkit.bench.reference import p1_ocp, p3_ocp
from ocpkit.ocp import OCP

START = np.array([0.0, 0.0, np.pi / 2])
GOAL = np.array([5.0, 5.0, np.pi / 2])


def build_p1(alpha: float = 1.0, horizon=None, goal=GOAL) -> OCP:
    """P1 of the spec (free tf unless `horizon` is given), from the reference module."""
    return p1_ocp(alpha, horizon=horizon, goal=goal)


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
    return p3_ocp()


def p3_line_guess():
    """The spec's guess: the straight line, hover thrust, tf = 10."""
    from ocpkit.dynamics import PlanarQuadrotor

    uh = PlanarQuadrotor().hover_thrust
    start, goal = np.array([0, 0, 5, 0, 0, 0.0]), np.array([10, 0, 7, 0, 0, 0.0])
    return {"x": lambda t: start + t / 10.0 * (goal - start), "u": [uh, uh], "tf": 10.0}
