"""The hyper-sensitive problem: a boundary-layer benchmark with an analytic optimum.

Patterson, Hager & Rao (2015), "A ph mesh refinement method for optimal control", Optimal
Control Applications and Methods 36(4), and the dymos hyper-sensitive example::

    minimize  J = 1/2 int_0^tf (x^2 + u^2) dt,   x' = -x + u,   x(0) = 1.5,  x(tf) = 1.

The optimum ``x*(t) = c1 exp(sqrt(2) t) + c2 exp(-sqrt(2) t)`` dives from 1.5 to 0 in a
layer of width about 1, cruises at 0, and resurfaces to 1 in the last unit of time: for a
long horizon a uniform mesh spends almost all its intervals on the cruise. The optimal
cost is written here in a form that does not overflow for large ``tf``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..dynamics import Model

__all__ = ["hypersensitive_ocp", "hypersensitive_optimum", "hypersensitive_state",
           "HYPERSENSITIVE_SOURCE"]

HYPERSENSITIVE_SOURCE = ("analytic (Patterson, Hager & Rao 2015, the dymos hyper-sensitive "
                         "example): J* = (A^2 (1+r) + c2^2 (1-r) e^2 - (1+r) c1^2 "
                         "- (1-r) c2^2) / 2")


def hypersensitive_optimum(tf: float) -> float:
    """The optimal cost for horizon `tf` (> 0).

    With ``r = sqrt(2)``, ``e = exp(-r tf)``: ``c1 = A e``, ``A = (1 - 1.5 e) / (1 - e^2)``,
    ``c2 = (1.5 - e) / (1 - e^2)``, and ``J* = (A^2 (1 + r) + c2^2 (1 - r) e^2
    - (1 + r) c1^2 - (1 - r) c2^2) / 2`` (the dymos formula with ``c1 exp(r tf) = A``).
    """
    r = math.sqrt(2.0)
    e = math.exp(-r * float(tf))
    A = (1.0 - 1.5 * e) / (1.0 - e * e)
    c2 = (1.5 - e) / (1.0 - e * e)
    c1 = A * e
    return 0.5 * (
        A * A * (1 + r) + c2 * c2 * (1 - r) * e * e - (1 + r) * c1 * c1 - (1 - r) * c2 * c2)


def hypersensitive_state(t: Any, tf: float) -> np.ndarray:
    """The optimal state ``x*(t)`` for horizon `tf`, shape of `t`:
    ``A exp(r (t - tf)) + c2 exp(-r t)`` (the stable form of ``c1 e^{rt} + c2 e^{-rt}``).
    """
    r = math.sqrt(2.0)
    e = math.exp(-r * float(tf))
    A = (1.0 - 1.5 * e) / (1.0 - e * e)
    c2 = (1.5 - e) / (1.0 - e * e)
    t = np.asarray(t, dtype=float)
    return A * np.exp(r * (t - tf)) + c2 * np.exp(-r * t)


def hypersensitive_ocp(tf: float = 1000.0):
    """The problem as an `OCP` with fixed horizon `tf` (default 1000)."""
    from ..ocp import OCP

    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: -x["x"] + u["u"],
                  name="hypersensitive")
    ocp = OCP(model, horizon=float(tf))
    ocp.initial_state([1.5])
    ocp.final_state([1.0])
    ocp.minimize(running=lambda x, u: 0.5 * (x["x"] ** 2 + u["u"] ** 2))
    return ocp
