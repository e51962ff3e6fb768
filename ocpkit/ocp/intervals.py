"""One interval of the dynamics and the running cost, for the shooting transcriptions.

``Phi(x, u, h, p) -> (x_next, q)`` integrates the model over a step ``h`` with the control
held, and the running cost with it (its quadrature ``q' = L(x, u)`` is integrated by the
same method, so forward Euler gives the left Riemann sum ``h L(x_k, u_k)`` of the reference
problems). Fixed-step methods give an SX function; CVODES (adaptive, for stiff dynamics)
an MX one, integrated on the normalized time ``s in [0, 1]`` so that ``h`` may be a
decision variable.
"""

from __future__ import annotations

import casadi as ca

from ..dynamics.discretization import euler_step, rk4_step
from ..errors import OCPDefinitionError
from .transcription import ProblemSpec

__all__ = ["INTEGRATORS", "interval_function", "check_integrator"]

INTEGRATORS = ("euler", "rk4", "cvodes")
_STEPS = {"euler": euler_step, "rk4": rk4_step}
#: CVODES tolerances: tight enough that the NLP sees a smooth map.
CVODES_OPTIONS = {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 20000}


def check_integrator(integrator: str) -> str:
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise OCPDefinitionError(
            f"`integrator` must be one of {', '.join(map(repr, INTEGRATORS))}, got {integrator!r}"
        )
    return integrator


def interval_function(spec: ProblemSpec, integrator: str, substeps: int = 1) -> ca.Function:
    """Build ``Phi(x, u, h, p) -> (x_next, q)`` for `spec`'s model and running cost.

    Parameters
    ----------
    spec : ProblemSpec
    integrator : {"euler", "rk4", "cvodes"}
    substeps : int
        Fixed steps per interval (ignored by CVODES, which adapts its own).
    """
    model = spec.model
    nx = model.nx
    d0 = ca.DM.zeros(model.nd)
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", model.nu)
    h = ca.SX.sym("h")
    if integrator == "cvodes":
        ode = h * model.f(x, u, spec.p_model, d0)
        quad = h * spec.L(x, u)
        dae = {"x": x, "p": ca.vertcat(u, h, spec.p), "ode": ode, "quad": quad}
        opts = dict(CVODES_OPTIONS)
        I = ca.integrator("cvodes_interval", "cvodes", dae, 0.0, 1.0, opts)
        xm, um, hm = ca.MX.sym("x", nx), ca.MX.sym("u", model.nu), ca.MX.sym("h")
        pm = ca.MX.sym("p", spec.p.numel())
        r = I(x0=xm, p=ca.vertcat(um, hm, pm))
        return ca.Function("interval", [xm, um, hm, pm], [r["xf"], r["qf"]],
                           ["x", "u", "h", "p"], ["x_next", "q"])

    def f_aug(z, u_, _p, d_):
        xs = z[:nx]
        return ca.vertcat(model.f(xs, u_, spec.p_model, d_), spec.L(xs, u_))

    z = ca.vertcat(x, 0)
    step = _STEPS[check_integrator(integrator)]
    for _ in range(substeps):
        z = step(f_aug, z, u, h / substeps, None, d0)
    return ca.Function("interval", [x, u, h, spec.p], [z[:nx], z[nx]], ["x", "u", "h", "p"],
                       ["x_next", "q"])
