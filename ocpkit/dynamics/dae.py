"""Semi-explicit index-1 DAEs: ``xdot = f(x, z, u, p, d)``, ``0 = g(x, z, u, p, d)``.

`build_dae` gives a `Model` with algebraic states its functions: ``f_z`` and ``g`` (SX, for
transcriptions that place the algebraic states themselves), and ``f``, the reduced ODE with
``z`` solved by Newton's method (``casadi.rootfinder``, an MX function), for evaluation,
rollouts and linearization (CasADi differentiates the root by the implicit function
theorem).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..errors import DimensionError, OCPDefinitionError

__all__ = ["build_dae"]


def _column(out: Any, n: int, what: str, meaning: str) -> ca.SX:
    if isinstance(out, (list, tuple)):
        out = ca.vertcat(*out)
    if not isinstance(out, (ca.SX, ca.MX, ca.DM)):
        out = ca.DM(np.asarray(out, dtype=float))
    if out.shape != (n, 1):
        raise DimensionError(f"`{what}` must return {n} {meaning}, got shape {out.shape}")
    return out


def build_dae(model: Any, named: Any) -> None:
    """Set ``f_z``, ``g``, ``f``, ``z_of``, ``z_root`` and the Jacobians of `model` (a
    `Model` with algebraic states); `named` is its `Named` view class.
    """
    nx, nz, name = model.nx, model.nz, model.name
    x, z = ca.SX.sym("x", nx), ca.SX.sym("z", nz)
    u, p, d = ca.SX.sym("u", model.nu), ca.SX.sym("p", model.np), ca.SX.sym("d", model.nd)
    views = [named(ca.vertcat(x, z), model.state_names + model.algebraic_names, "state"),
             named(u, model.control_names, "control"), named(p, model.param_names, "parameter")]
    if model.nd:
        views.append(named(d, model.disturbance_names, "disturbance"))
    try:
        xdot = _column(model._ode(*views), nx, "ode", "derivatives (one per state)")
        res = _column(model._alg(*views), nz, "alg", "residuals (one per algebraic state)")
    except (RuntimeError, NotImplementedError) as exc:
        raise OCPDefinitionError(
            f"a DAE's `ode` and `alg` must have an SX form (MX-only operations such as a "
            f"linear-solver plugin are supported in ODE models only): {exc}") from None
    if isinstance(xdot, ca.MX) or isinstance(res, ca.MX):
        raise OCPDefinitionError("a DAE's `ode` and `alg` must have an SX form (got MX); "
                                 "MX models are supported as ODEs")
    rank = ca.sprank(ca.jacobian(res, z).sparsity())
    if rank < nz:  # Newton would stop in "Rootfinder::init: singularity" at the first use
        free = [n for j, n in enumerate(model.algebraic_names)
                if not ca.depends_on(res, z[j])]
        which = f" (`alg` does not depend on {', '.join(free)})" if free else ""
        raise OCPDefinitionError(
            f"`alg` must determine every algebraic state: its Jacobian with respect to "
            f"`algebraics` has structural rank {rank}, expected {nz}{which}; an index-1 DAE "
            "needs as many independent algebraic equations as algebraic states")
    ins, names = [x, z, u, p, d], ["x", "z", "u", "p", "d"]
    model.f_z = ca.Function(f"{name}_ode_z", ins, [xdot], names, ["xdot"])
    model.g = ca.Function(f"{name}_alg", ins, [res], names, ["residual"])
    G = ca.Function(f"{name}_G", [z, ca.vertcat(x, u, p, d)], [res])
    root = ca.rootfinder(f"{name}_root", "newton", G, {"error_on_fail": True})
    xm, um = ca.MX.sym("x", nx), ca.MX.sym("u", model.nu)
    pm, dm = ca.MX.sym("p", model.np), ca.MX.sym("d", model.nd)
    zs = root(ca.DM.zeros(nz), ca.vertcat(xm, um, pm, dm))
    fx = model.f_z(xm, zs, um, pm, dm)
    mins, mnames = [xm, um, pm, dm], ["x", "u", "p", "d"]
    model.f = ca.Function(f"{name}_ode", mins, [fx], mnames, ["xdot"])
    model.z_of = ca.Function(f"{name}_z", mins, [zs], mnames, ["z"])
    #: ``root(z_start, [x; u; p; d]) -> z``: Newton from a given start (a plan's own z)
    model.z_root = root
    model._jac = ca.Function(f"{name}_jac", mins, [ca.jacobian(fx, xm), ca.jacobian(fx, um)],
                             mnames, ["A", "B"])
