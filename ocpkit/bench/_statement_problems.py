"""Benchmark problems of the complete statement (issue 12): an integral constraint and a DAE.

- ``isoperimetric``: the curve ``y(s)`` over [0, 1] with ``y(0) = y(1) = 0`` and length 1.2
  (``ocp.integral``) enclosing the most area: a circular arc, its area in closed form.
- ``dae-index1``: ``x' = z - x + u``, ``0 = exp(z) - 1 - x^2`` (semi-explicit, index 1),
  ``x: 1 -> 0.2`` in 2 s, ``J = int x^2 + u^2``; the reference is the reduced ODE's optimum.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial
from typing import Any

import casadi as ca
import numpy as np

from ..dynamics import Model
from .problem import Problem, Reference

__all__ = ["statement_problems", "ARC_LENGTH", "arc_area"]

ARC_LENGTH = 1.2


def arc_area(length: float) -> float:
    """Area between the chord [0, 1] and the circular arc of `length` over it (1 < L < pi/2)."""
    lo, hi = 1e-9, np.pi / 2
    for _ in range(200):  # sin(t) / t = 1 / L, decreasing in t: bisection
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sin(mid) / mid > 1.0 / length else (lo, mid)
    theta = 0.5 * (lo + hi)
    R = 0.5 / np.sin(theta)
    return float(R ** 2 * (theta - np.sin(theta) * np.cos(theta)))


def _slope_model() -> Model:
    return Model(["y"], ["slope"], lambda x, u, p: [u["slope"]], name="curve")


def _build_isoperimetric(length: float) -> Any:
    from ..ocp import OCP

    ocp = OCP(_slope_model(), horizon=1.0)
    ocp.initial_state([0.0])
    ocp.final_state([0.0])
    arc = ocp.integral(lambda x, u: ca.sqrt(1 + u["slope"] ** 2))
    ocp.subject_to_final(lambda xf, tf: arc == length)
    ocp.minimize(running=lambda x, u: -x["y"])
    return ocp


def _half_sine(t: float) -> list[float]:
    return [0.3 * np.sin(np.pi * t)]


def _half_sine_slope(t: float) -> list[float]:
    return [0.3 * np.pi * np.cos(np.pi * t)]


def _guess_isoperimetric(spec: Mapping[str, Any]) -> dict[str, Any]:
    # A flat start has zero slopes, where the length's gradient vanishes: a half sine.
    return {"x": _half_sine, "u": _half_sine_slope}


def _dae_model() -> Model:
    return Model(["x"], ["u"], lambda x, u, p: [x["z"] - x["x"] + u["u"]], algebraics=["z"],
                 alg=lambda x, u, p: ca.exp(x["z"]) - 1 - x["x"] ** 2, name="dae_index1")


def _build_dae() -> Any:
    from ..ocp import OCP

    ocp = OCP(_dae_model(), horizon=2.0)
    ocp.initial_state([1.0])
    ocp.final_state([0.2])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    return ocp


def statement_problems() -> list[Problem]:
    """The isoperimetric and the DAE problem, new objects each call."""
    return [
        Problem(
            name="isoperimetric",
            description=f"curve over [0, 1] of length {ARC_LENGTH:g} enclosing the most area "
                        "(an integral constraint): a circular arc",
            build=partial(_build_isoperimetric, ARC_LENGTH),
            references=(Reference(-arc_area(ARC_LENGTH), "closed form: circular arc", tf=1.0),),
            features=("fixed-time", "integral-constraint", "nonlinear"),
            guess=_guess_isoperimetric,
        ),
        Problem(
            name="dae-index1",
            description="semi-explicit index-1 DAE x' = z - x + u, 0 = exp(z) - 1 - x^2, "
                        "x: 1 -> 0.2 in 2 s, J = int x^2 + u^2",
            build=_build_dae,
            references=(Reference(
                0.6519681633127, "the reduced ODE x' = log(1 + x^2) - x + u: ocpkit "
                "DirectCollocation Radau3 N = 100 and 200, IPOPT tol 1e-12 (agree to 1e-12)",
                tf=2.0),),
            features=("fixed-time", "dae", "nonlinear"),
        ),
    ]
