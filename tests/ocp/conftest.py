"""Fixtures for the OCP tests: reference problem P1 built through the public API."""

import numpy as np
import pytest

from ocpkit.bench.reference import P1_GOAL, P1_START, p1_ocp, p3_ocp
from ocpkit.ocp import OCP

START = np.array(P1_START)
GOAL = np.array(P1_GOAL)


def build_p1(alpha: float = 1.0, horizon=None, goal=GOAL) -> OCP:
    """P1 of the spec (free tf unless `horizon` is given), from the reference module."""
    return p1_ocp(alpha, horizon=horizon, goal=goal)


@pytest.fixture
def p1():
    return build_p1()


def build_p3():
    """P3's plan: planar quadrotor from hover to hover over the obstacle, free tf."""
    return p3_ocp()
