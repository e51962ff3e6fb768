"""Shooting transcriptions: `MultipleShooting` (states and controls are variables)."""

from __future__ import annotations

import casadi as ca
from numpy.typing import ArrayLike

from .._validation import check_int
from ..dynamics.discretization import euler_step, rk4_step
from ..errors import OCPDefinitionError
from .nlp import PRIO_DYNAMICS, NLPBuilder
from .transcription import ProblemSpec, Transcription

__all__ = ["MultipleShooting", "SHOOTING_INTEGRATORS", "stage_function"]

SHOOTING_INTEGRATORS = ("euler", "rk4")
_STEPS = {"euler": euler_step, "rk4": rk4_step}


def stage_function(spec: ProblemSpec, integrator: str, substeps: int) -> ca.Function:
    """``Phi(x, u, h, p) -> (x_next, q)``: one interval of the dynamics and the running cost.

    The running cost is integrated with the same integrator as the states (its quadrature
    is an extra state ``q' = L(x, u)``), so Euler gives the left Riemann sum
    ``h L(x_k, u_k)`` of the reference problems.
    """
    model = spec.model
    nx = model.nx
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", model.nu)
    h = ca.SX.sym("h")
    d0 = ca.DM.zeros(model.nd)

    def f_aug(z, u_, pz, d_):
        xs = z[:nx]
        return ca.vertcat(model.f(xs, u_, spec.p_model, d_), spec.L(xs, u_))

    z = ca.vertcat(x, 0)
    step = _STEPS[integrator]
    for _ in range(substeps):
        z = step(f_aug, z, u, h / substeps, None, d0)
    return ca.Function("stage", [x, u, h, spec.p], [z[:nx], z[nx]], ["x", "u", "h", "p"],
                       ["x_next", "q"])


class MultipleShooting(Transcription):
    """Multiple shooting: states at the N+1 nodes and piecewise-constant controls are variables.

    Continuity ``x_{k+1} = F(x_k, u_k, h_k)`` comes from the model's discretization;
    ``h_k = tf * mesh_k`` (``tf / N`` on a uniform mesh), so a free final time enters every
    interval.

    Parameters
    ----------
    N : int
        Number of intervals, >= 1.
    integrator : {"euler", "rk4"}
        Fixed-step integrator over each interval.
    substeps : int, optional
        Integrator steps per interval (default 1).
    mesh : array_like, shape (N,), optional
        Interval fractions of the horizon, positive, summing to 1 (default uniform).
    """

    name = "ms"

    def __init__(self, N: int, integrator: str = "euler", substeps: int = 1,
                 mesh: ArrayLike | None = None) -> None:
        super().__init__(N, mesh)
        if integrator not in SHOOTING_INTEGRATORS:
            raise OCPDefinitionError(
                f"`integrator` must be one of {', '.join(map(repr, SHOOTING_INTEGRATORS))}, "
                f"got {integrator!r}"
            )
        self.integrator = integrator
        self.substeps = check_int(substeps, "substeps", 1)

    def key(self) -> tuple:
        return super().key() + (self.integrator, self.substeps)

    def __repr__(self) -> str:
        return f"MultipleShooting(N={self.N}, integrator={self.integrator!r}, substeps={self.substeps})"

    def _transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, Ts: list) -> tuple:
        model, N = spec.model, self.N
        tau = self.tau
        hs = self.step_lengths(spec, Ts)
        phi = stage_function(spec, self.integrator, self.substeps)
        xs = [nlp.variable(model.nx, "x", k, tau=tau[k], label="state", node=k) for k in range(N + 1)]
        us = [nlp.variable(model.nu, "u", k, tau=tau[k], label="control", node=k) for k in range(N)]
        J = 0
        names = model.state_names
        for k in range(N):
            x_next, q = phi(xs[k], us[k], hs[k], spec.p)
            nlp.constrain(xs[k + 1] - x_next, 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                          labels=[f"continuity of {n} at interval {k}" for n in names])
            J = J + q
        return ca.horzcat(*xs), ca.horzcat(*us), J
