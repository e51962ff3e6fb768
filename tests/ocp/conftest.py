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
