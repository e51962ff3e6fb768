"""Fixed-step integrators (forward Euler, classical RK4) as SX CasADi functions."""

from __future__ import annotations

from typing import Any

import casadi as ca

from .._validation import check_int
from ..errors import OCPDefinitionError

__all__ = ["METHODS", "step_function", "euler_step", "rk4_step"]

METHODS = ("euler", "rk4")


def euler_step(f, x, u, h, p, d):
    """One forward-Euler step ``x + h f(x, u, p, d)``."""
    return x + h * f(x, u, p, d)


def rk4_step(f, x, u, h, p, d):
    """One classical fourth-order Runge-Kutta step with piecewise-constant ``u`` and ``d``."""
    k1 = f(x, u, p, d)
    k2 = f(x + h / 2 * k1, u, p, d)
    k3 = f(x + h / 2 * k2, u, p, d)
    k4 = f(x + h * k3, u, p, d)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


_STEPS = {"euler": euler_step, "rk4": rk4_step}


def step_function(model: Any, method: str = "euler", substeps: int = 1) -> ca.Function:
    """Build ``F(x, u, h, p, d) -> x_next`` for `model`: `substeps` steps of ``h/substeps``.

    Parameters
    ----------
    model : Model
        The model whose dynamics are stepped.
    method : {"euler", "rk4"}
        The fixed-step integrator.
    substeps : int, >= 1
        Number of equal substeps of each step.

    Returns
    -------
    casadi.Function
        An SX function (MX for a model whose ``f`` is MX) with inputs x (nx,), u (nu,),
        h (scalar), p (np,), d (nd,).
    """
    if method not in _STEPS:
        raise OCPDefinitionError(
            f"`method` must be one of {', '.join(map(repr, METHODS))}, got {method!r}"
        )
    substeps = check_int(substeps, "substeps")
    sym = ca.SX if model.f.is_a("SXFunction") else ca.MX  # a DAE's f is MX
    x = sym.sym("x", model.nx)
    u = sym.sym("u", model.nu)
    h = sym.sym("h")
    p = sym.sym("p", model.np)
    d = sym.sym("d", model.nd)
    step = _STEPS[method]
    xn = x
    for _ in range(substeps):
        xn = step(model.f, xn, u, h / substeps, p, d)
    return ca.Function(
        f"{model.name}_{method}{substeps}",
        [x, u, h, p, d],
        [xn],
        ["x", "u", "h", "p", "d"],
        ["x_next"],
    )
