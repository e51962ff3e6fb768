"""Benchmark problems from the peers' test suites (issue 23): a model with no controls and a
problem that rewards a shaped control.

- ``hull``: dymos' Hull problem, ``x' = u`` with ``u`` a design variable (the model has no
  control), ``x(0) = 1.5``, ``tf = 5``, ``J = 5 x(tf)^2 / 2 + int u^2 / 2``; the closed form
  ``u = -c x0 / (1 + c tf)``, ``J = c x0^2 / (2 (1 + c tf))`` with ``c = 5``, exact for every
  transcription (the state is linear in time).
- ``lq-smooth``: ``x' = u``, ``x(0) = 1``, ``J = int_0^1 x^2 + u^2``, whose optimal control
  ``u = -sinh(1 - t) / cosh(1)`` is smooth: ``J = tanh(1)`` (Riccati). RK4 shooting with
  N = 10 is 6e-4 off with piecewise-constant controls and 1e-6 with
  ``controls="linear"`` or ``"cubic"``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import Model
from .problem import Problem, Reference

__all__ = ["peer_problems", "HULL_X0", "HULL_TF", "HULL_C", "hull_optimum"]

HULL_X0, HULL_TF, HULL_C = 1.5, 5.0, 5.0


def hull_optimum(x0: float = HULL_X0, tf: float = HULL_TF, c: float = HULL_C) -> float:
    """The Hull problem's optimal cost ``c x0^2 / (2 (1 + c tf))``."""
    return c * x0 ** 2 / (2 * (1 + c * tf))


def _hull_model() -> Model:
    return Model(states=["x"], controls=[], ode=lambda x, u, p: [p["u"]], params={"u": 0.0},
                 name="hull")


def _build_hull() -> Any:
    from ..ocp import OCP

    ocp = OCP(_hull_model(), horizon=HULL_TF)
    ocp.initial_state([HULL_X0])
    u = ocp.variable("u")  # the model's parameter, optimized
    ocp.minimize(running=lambda x, _u: u ** 2 / 2,
                 terminal=lambda xf, tf: HULL_C * xf["x"] ** 2 / 2)
    return ocp


def _lq_model() -> Model:
    return Model(["x"], ["u"], lambda x, u, p: [u["u"]], name="lq_smooth")


def _build_lq() -> Any:
    from ..ocp import OCP

    ocp = OCP(_lq_model(), horizon=1.0)
    ocp.initial_state([1.0])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    return ocp


def peer_problems() -> list[Problem]:
    """The Hull and the smooth-control problem, new objects each call."""
    return [
        Problem(
            name="hull",
            description="dymos' Hull problem: x' = u, u a design variable (no control), "
                        "min 5 x(tf)^2 / 2 + int u^2 / 2, x(0) = 1.5, tf = 5",
            build=_build_hull,
            references=(Reference(hull_optimum(), "closed form: c x0^2 / (2 (1 + c tf))",
                                  tf=HULL_TF),),
            features=("fixed-time", "no-controls", "design-variables"),
        ),
        Problem(
            name="lq-smooth",
            description="x' = u, x(0) = 1, min int_0^1 x^2 + u^2: a smooth optimal control "
                        "(MultipleShooting(controls='linear' or 'cubic') reaches it on 10 "
                        "intervals)",
            build=_build_lq,
            references=(Reference(float(np.tanh(1.0)), "closed form: x0^2 tanh(T) (Riccati)",
                                  tf=1.0),),
            features=("fixed-time", "control-shape", "linear-quadratic"),
        ),
    ]
