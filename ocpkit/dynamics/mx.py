"""Models whose ``ode`` builds MX: a linear solver plugin (``ca.solve(M(q), rhs, "lapacklu")``),
an external `casadi.Function`, anything with no SX form.

`build_mx` evaluates the ode on MX symbols, then expands the function to SX where every
operation has an SX form (so the rest of ocpkit sees an ordinary SX model); otherwise the
model's `f` stays MX and the transcriptions assemble the NLP in MX, without expansion.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from ..errors import OCPDefinitionError

__all__ = ["build_mx"]


def build_mx(model: Any) -> None:
    """Set ``f`` and the Jacobians of `model` from its ode evaluated on MX symbols."""
    x, u = ca.MX.sym("x", model.nx), ca.MX.sym("u", model.nu)
    p, d = ca.MX.sym("p", model.np), ca.MX.sym("d", model.nd)
    xdot = model._call_ode(x, u, p, d)
    ins, names = [x, u, p, d], ["x", "u", "p", "d"]
    free = [
        str(s) for s in ca.symvar(xdot) if not any(ca.depends_on(s, a) for a in ins if a.numel())]
    if free:
        raise OCPDefinitionError(
            f"`ode` uses symbols that are not the model's states, controls, parameters or "
            f"disturbances: {free} (declare them as `params`, or build the ode from the given "
            f"views x, u, p)")
    f = ca.Function(f"{model.name}_ode", ins, [xdot], names, ["xdot"])
    jac = ca.Function(f"{model.name}_jac", ins, [ca.jacobian(xdot, x), ca.jacobian(xdot, u)],
                      names, ["A", "B"])
    model.f, model._jac = _expanded(f), _expanded(jac)


def _expanded(fun: ca.Function) -> ca.Function:
    """`fun` as an SX function if every operation has an SX form, else `fun` itself."""
    try:
        return fun.expand()
    except RuntimeError:  # e.g. "eval_sx not defined for LapackLu": the model stays MX
        return fun
