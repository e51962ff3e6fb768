"""One interval of the dynamics and the running cost, for the shooting transcriptions.

``Phi(x, u, h, t0, p, v) -> (x_next, q)`` integrates the model over a step ``h`` with the
control held, and the running cost with it (its quadrature ``q' = L(x, u)`` is integrated by the
same method, so forward Euler gives the left Riemann sum ``h L(x_k, u_k)`` of the reference
problems; the integrals of `OCP.integral` are integrated along). Fixed-step methods give an
SX function; CVODES (adaptive, for stiff dynamics) an MX one, integrated on the
normalized time ``s in [0, 1]`` so that ``h`` may be a decision variable.
"""

from __future__ import annotations

import casadi as ca

from ...dynamics.discretization import euler_step, rk4_step
from ...errors import OCPDefinitionError
from ..statement.spec import ProblemSpec

__all__ = ["INTEGRATORS", "interval_function", "check_integrator"]

INTEGRATORS = ("euler", "rk4", "cvodes")
_STEPS = {"euler": euler_step, "rk4": rk4_step}
#: CVODES tolerances: tight enough that the NLP sees a smooth map.
CVODES_OPTIONS = {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 20000}


def check_integrator(integrator: str) -> str:
    """`integrator` if it is one of `INTEGRATORS`, else `OCPDefinitionError`."""
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise OCPDefinitionError(
            f"`integrator` must be one of {', '.join(map(repr, INTEGRATORS))}, got {integrator!r}"
        )
    return integrator


def interval_function(spec: ProblemSpec, integrator: str, substeps: int = 1) -> ca.Function:
    """Build ``Phi(x, u, h, t0, p, v) -> (x_next, q)`` for `spec`'s model and running cost.

    ``q``, shape (1 + nE, 1), is the interval's quadrature of the running cost and of the
    integrals, by the same method as the states; ``t0`` is the interval's start time (each
    stage of a step sees its own time).

    Parameters
    ----------
    spec : ProblemSpec
        The statement as a transcription sees it.
    integrator : {"euler", "rk4", "cvodes"}
        How an interval is integrated.
    substeps : int
        Fixed steps per interval (ignored by CVODES, which adapts its own).
    """
    model = spec.model
    nx, nv = model.nx, int(spec.v.numel())
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", model.nu)
    h, t0 = ca.SX.sym("h"), ca.SX.sym("t0")
    p, v = spec.p, spec.v
    nq = 1 + spec.nE
    if spec.mx:  # the model has no SX form: the interval in MX, not expanded
        x, u = ca.MX.sym("x", nx), ca.MX.sym("u", model.nu)
        h, t0 = ca.MX.sym("h"), ca.MX.sym("t0")
        p, v = ca.MX.sym("p", p.numel()), ca.MX.sym("v", nv)
    dynamics = spec.dynamics
    assert dynamics is not None  # an ODE: a DAE's interval is `idas_interval`
    if integrator == "cvodes":
        s = type(x).sym("s")
        t = t0 + s * h
        ode = h * dynamics(x, u, p, v)
        quad = h * spec.quadrature(x, u, t, p, v)
        dae = {"x": x, "t": s, "p": ca.vertcat(u, h, t0, p, v), "ode": ode, "quad": quad}
        # The quadratures under error control too: else a cost or an integral that varies
        # faster than the states (a function of time) is integrated on the states' steps
        # (int_0^1 s ds came out as 0.77 with x' = 0).
        opts = dict(CVODES_OPTIONS, quad_err_con=True)
        integ = ca.integrator("cvodes_interval", "cvodes", dae, 0.0, 1.0, opts)
        xm, um = ca.MX.sym("x", nx), ca.MX.sym("u", model.nu)
        hm, tm = ca.MX.sym("h"), ca.MX.sym("t0")
        pm, vm = ca.MX.sym("p", p.numel()), ca.MX.sym("v", nv)
        r = integ(x0=xm, p=ca.vertcat(um, hm, tm, pm, vm))
        return ca.Function("interval", [xm, um, hm, tm, pm, vm], [r["xf"], r["qf"]],
                           ["x", "u", "h", "t0", "p", "v"], ["x_next", "q"])

    timed = spec.uses_time
    sym = type(x)

    def f_aug(z, u_, _p, _d):
        xs = z[:nx]
        t = z[nx + nq] if timed else 0.0
        out = [dynamics(xs, u_, p, v), spec.quadrature(xs, u_, t, p, v)]
        if timed:
            out.append(1)
        return ca.vertcat(*out)

    z = ca.vertcat(x, sym.zeros(nq), t0) if timed else ca.vertcat(x, sym.zeros(nq))
    step = _STEPS[check_integrator(integrator)]
    for _ in range(substeps):
        z = step(f_aug, z, u, h / substeps, None, None)
    return ca.Function("interval", [x, u, h, t0, p, v], [z[:nx], z[nx:nx + nq]],
                       ["x", "u", "h", "t0", "p", "v"], ["x_next", "q"])


def dae_interval_function(spec: ProblemSpec, integrator: str, substeps: int = 1) -> ca.Function:
    """``Phi(x, u, Z, h, t0, p, v) -> (x_next, q, res)`` for a semi-explicit DAE.

    An implicit step solved by the NLP: the algebraic states of every integrator stage
    (one per Euler step, four per RK4 step) are the input ``Z``, shape (nz * stages, 1),
    and ``res``, of the same shape, their algebraic residuals at those stages, which the
    transcription constrains to zero. Then every stage's derivative is the reduced ODE's.
    """
    if integrator == "cvodes":
        return idas_interval_function(spec)
    if integrator not in ("euler", "rk4"):
        raise OCPDefinitionError(
            f"`integrator={integrator!r}` cannot hold a DAE here; use 'euler' or 'rk4' "
            f"(each stage's algebraic states become NLP variables) or DirectCollocation")
    model = spec.model
    nx, nz = model.nx, spec.nz
    stages = substeps * (1 if integrator == "euler" else 4)
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", model.nu)
    h, t0 = ca.SX.sym("h"), ca.SX.sym("t0")
    Z = ca.SX.sym("Z", nz * stages)
    p, v = spec.p, spec.v
    nq = 1 + spec.nE
    zs = iter(ca.vertsplit(Z, nz))
    res = []
    alg, dynamics_z = spec.alg, spec.dynamics_z
    assert alg is not None and dynamics_z is not None  # a DAE

    def F(w, u_):
        xs, t = w[:nx], w[nx + nq]
        zk = next(zs)
        res.append(alg(xs, zk, u_, p, v))
        return ca.vertcat(dynamics_z(xs, zk, u_, p, v), spec.quadrature(xs, u_, t, p, v), 1)

    w = ca.vertcat(x, ca.SX.zeros(nq), t0)
    hs = h / substeps
    for _ in range(substeps):
        if integrator == "euler":
            w = w + hs * F(w, u)
        else:
            k1 = F(w, u)
            k2 = F(w + hs / 2 * k1, u)
            k3 = F(w + hs / 2 * k2, u)
            k4 = F(w + hs * k3, u)
            w = w + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("dae_interval", [x, u, Z, h, t0, p, v],
                       [w[:nx], w[nx:nx + nq], ca.vertcat(*res)],
                       ["x", "u", "Z", "h", "t0", "p", "v"], ["x_next", "q", "res"])


def idas_interval_function(spec: ProblemSpec) -> ca.Function:
    """``Phi(x, u, Z, h, t0, p, v) -> (x_next, q, res)`` by IDAS (adaptive, for a DAE).

    ``Z`` (nz,) is an NLP variable: the algebraic states at the interval's start, held
    consistent by the NLP (``res``, their residual there, is constrained to zero) and the
    start of IDAS's own consistent initialization; so the interval is an implicit step
    with the signature of the fixed-step one.
    """
    model = spec.model
    assert spec.dynamics_z is not None and spec.alg is not None  # a DAE
    nx, nz, nv = model.nx, spec.nz, int(spec.v.numel())
    x, z, u = ca.SX.sym("x", nx), ca.SX.sym("z", nz), ca.SX.sym("u", model.nu)
    h, t0, s = ca.SX.sym("h"), ca.SX.sym("t0"), ca.SX.sym("s")
    p, v = spec.p, spec.v
    dae = {"x": x, "z": z, "t": s, "p": ca.vertcat(u, h, t0, p, v),
           "ode": h * spec.dynamics_z(x, z, u, p, v), "alg": spec.alg(x, z, u, p, v),
           "quad": h * spec.quadrature(x, u, t0 + s * h, p, v)}
    integ = ca.integrator("idas_interval", "idas", dae, 0.0, 1.0,
                      dict(CVODES_OPTIONS, quad_err_con=True))
    xm, um, Zm = ca.MX.sym("x", nx), ca.MX.sym("u", model.nu), ca.MX.sym("Z", nz)
    hm, tm = ca.MX.sym("h"), ca.MX.sym("t0")
    pm, vm = ca.MX.sym("p", p.numel()), ca.MX.sym("v", nv)
    r = integ(x0=xm, z0=Zm, p=ca.vertcat(um, hm, tm, pm, vm))
    res = spec.alg(xm, Zm, um, pm, vm)
    return ca.Function("idas_interval", [xm, um, Zm, hm, tm, pm, vm], [r["xf"], r["qf"], res],
                       ["x", "u", "Z", "h", "t0", "p", "v"], ["x_next", "q", "res"])
