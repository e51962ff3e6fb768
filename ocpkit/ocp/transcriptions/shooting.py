"""Shooting transcriptions: `MultipleShooting` and `SingleShooting`."""

from __future__ import annotations

from functools import partial

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..._validation import MAX_STEPS, check_int
from ...errors import OCPDefinitionError
from ..nlp.builder import NLP, PRIO_DYNAMICS, PRIO_PATH, NLPBuilder
from ..solvers.base import Solver
from ..statement.spec import ProblemSpec
from .base import Transcription
from .control_shapes import check_shape, shaped_interval_function, transcribe_shaped
from .globals import Globals
from .interpolant import Interpolant
from .intervals import check_integrator, dae_interval_function, interval_function
from .substeps import check_substeps, constrain_substeps

__all__ = ["MultipleShooting", "SingleShooting"]


class _Shooting(Transcription):
    """Shared settings of the shooting methods: an integrator over each interval."""

    #: RK4: at equal N as cheap as Euler to solve and orders of magnitude more accurate
    #: (``benchmarks/default_integrator.py``).
    default_integrator = "rk4"

    def __init__(self, N: int, integrator: str | None = None, substeps: int = 1,
                 mesh: ArrayLike | None = None, controls: str = "constant") -> None:
        super().__init__(N, mesh)
        self.integrator = check_integrator(self.default_integrator if integrator is None
                                           else integrator)
        self.substeps = check_int(substeps, "substeps", 1, MAX_STEPS)
        if self.N * self.substeps > MAX_STEPS:
            raise ValueError(
                f"`N` x `substeps` must be <= {MAX_STEPS:,} integrator steps (more would need "
                f"more memory and time than a solve can take), got {self.N:,} x "
                f"{self.substeps:,} = {self.N * self.substeps:,}"
            )
        self.controls = check_shape(controls, self.N)

    @property
    def needs_mx(self) -> bool:
        return self.integrator == "cvodes"

    def method_key(self) -> tuple:
        shape = () if self.controls == "constant" else (self.controls,)
        return super().method_key() + (self.integrator, self.substeps) + shape

    def interpolant(self, nlp: NLP) -> Interpolant:
        """The states between the nodes follow this method's integrator (`interval_step`),
        with a shaped control through its coefficients at ``nlp.control_roots``.
        """
        if self.controls != "constant":
            return Interpolant(step=partial(self._shaped_step,
                                            np.asarray(nlp.control_roots, dtype=float)))
        return Interpolant(step=self.interval_step)

    def interval_step(self, spec: ProblemSpec) -> ca.Function | None:
        """``Phi(x, u, h, t0, p, v) -> (x_next, q)`` of this method's integrator with its
        substeps over a step ``h`` (None for a DAE, whose implicit steps need their
        algebraic states: straight lines then).
        """
        if spec.nz:
            return None
        return interval_function(spec, self.integrator, self.substeps)

    def _shaped_step(self, roots: np.ndarray, spec: ProblemSpec) -> ca.Function | None:
        """`interval_step` with a shaped control: ``Phi(x, Uk, h, t0, p, v, frac)``
        (`control_shapes.shaped_interval_function`); None for a DAE.
        """
        if spec.nz:
            return None
        return shaped_interval_function(spec, self.integrator, self.substeps, roots)

    def check_spec(self, spec: ProblemSpec) -> None:
        check_substeps(self, spec)
        if spec.nz and self.integrator not in ("euler", "rk4", "cvodes"):
            raise OCPDefinitionError(
                f"{type(self).__name__}(integrator={self.integrator!r}) cannot hold a DAE "
                f"(the model has algebraic states {list(spec.model.algebraic_names)}): use "
                f"integrator='euler', 'rk4' or 'cvodes' (IDAS), or DirectCollocation")

    def solver_defaults(self, solver: Solver) -> dict:
        # Exact Hessians through CVODES need second-order sensitivities at every iteration;
        # a quasi-Newton Hessian took P1 from 23 s to 7 s (single shooting), 2.8 s to 1.6 s
        # (multiple shooting) for a few more iterations.
        if self.integrator == "cvodes":
            return dict(solver.quasi_newton)
        return {}

    def __repr__(self) -> str:
        shape = "" if self.controls == "constant" else f", controls={self.controls!r}"
        return (f"{type(self).__name__}(N={self.N}, integrator={self.integrator!r}, "
                f"substeps={self.substeps}{shape})")


class MultipleShooting(_Shooting):
    """Multiple shooting: states at the N+1 nodes and piecewise-constant controls are variables.

    Continuity ``x_{k+1} = F(x_k, u_k, h_k)`` comes from the integrator; ``h_k = tf mesh_k``
    (``tf / N`` on a uniform mesh), so a free final time enters every interval.

    Parameters
    ----------
    N : int
        Number of intervals, >= 1.
    integrator : {"euler", "rk4", "cvodes"}
        Integrator over each interval (default "rk4"; the reference problems are stated
        with ``integrator="euler"``).
    substeps : int, optional
        Fixed integrator steps per interval (default 1).
    mesh : array_like, shape (N,), optional
        Interval fractions of the horizon, positive, summing to 1 (default uniform).
    controls : {"constant", "linear", "cubic"}, optional
        The control's shape (`ocpkit.ocp.transcriptions.control_shapes`): piecewise
        constant (default), continuous piecewise linear (the node values are variables)
        or a C² cubic B-spline over the mesh (N >= 3); bounds hold everywhere.
    """

    name = "ms"

    def _transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, Ts: list, gl: Globals) -> tuple:
        if self.controls != "constant":
            return transcribe_shaped(self, spec, nlp, Ts, gl, states=True)
        model, N, tau = spec.model, self.N, self.tau
        hs = self.step_lengths(spec, Ts)
        xs = [nlp.variable(model.nx, "x", k, tau=tau[k], label="state",
                           node=k) for k in range(N + 1)]
        us = [nlp.variable(model.nu, "u", k, tau=tau[k], label="control", node=k) for k in range(N)]
        if spec.nz:
            return self._transcribe_dae(spec, nlp, gl, xs, us, hs)
        phi = interval_function(spec, self.integrator, self.substeps)
        names = model.state_names
        Q = None
        if nlp.sym is ca.SX:  # all intervals in a few symbolic calls (the same expressions)
            x_next, q = phi.map(N)(ca.horzcat(*xs[:N]), ca.horzcat(*us),
                                   ca.horzcat(*[ca.SX(h) for h in hs]), gl.T(range(N)), nlp.p,
                                   gl.V(range(N)))
            defects = ca.horzsplit(ca.horzcat(*xs[1:]) - x_next)
            J = ca.sum2(q[0, :])
            if spec.nE:
                Q = ca.horzsplit(q[1:, :])
        else:
            defects, J, Q = [], 0, []
            for k in range(N):
                x_k, q = phi(xs[k], us[k], hs[k], gl.t(k), nlp.p, gl.v(k))
                defects.append(xs[k + 1] - x_k)
                J = J + q[0]
                Q.append(q[1:])
        for k in range(N):
            nlp.constrain(defects[k], 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                          labels=[f"continuity of {n} at interval {k}" for n in names])
        constrain_substeps(self, spec, nlp, ca.horzcat(*xs), hs, gl, lambda k: us[k])
        return ca.horzcat(*xs), ca.horzcat(*us), J, (Q if spec.nE else None)

    def _transcribe_dae(self, spec: ProblemSpec, nlp: NLPBuilder, gl: Globals, xs, us, hs):
        """Multiple shooting of a DAE: each interval's stage algebraic states are variables
        of its stage, with their algebraic residuals as rows (an implicit step); with
        ``integrator="cvodes"`` IDAS integrates the DAE from the interval's start.
        """
        model, N, tau = spec.model, self.N, self.tau
        phi = dae_interval_function(spec, self.integrator, self.substeps)
        nZ = int(phi.numel_in(2))
        names, alg_names = model.state_names, model.algebraic_names
        stages = nZ // spec.nz
        J, Q = 0, []
        for k in range(N):
            Z = nlp.variable(nZ, "z", k, tau=tau[k], label="algebraic state", node=k)
            x_k, q, res = phi(xs[k], us[k], Z, hs[k], gl.t(k), nlp.p, gl.v(k))
            nlp.constrain(xs[k + 1] - x_k, 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                          labels=[f"continuity of {n} at interval {k}" for n in names])
            nlp.constrain(res, 0.0, 0.0, stage=k, prio=PRIO_PATH,
                          labels=[f"algebraic equation of {n} at interval {k}, stage {s}"
                                  for s in range(stages) for n in alg_names])
            J = J + q[0]
            Q.append(q[1:])
        constrain_substeps(self, spec, nlp, ca.horzcat(*xs), hs, gl, lambda k: us[k])
        return ca.horzcat(*xs), ca.horzcat(*us), J, (Q if spec.nE else None)


class SingleShooting(_Shooting):
    """Single shooting: only the controls (the initial state, and tf) are variables.

    States come from integrating forward from ``x_0``; path constraints and state bounds are
    constraint rows at every node. Cheap in variables, but every state depends on every
    earlier control, so the Jacobian is dense and unstable dynamics make it ill-conditioned.

    Parameters
    ----------
    N : int
        Number of intervals, >= 1.
    integrator : {"rk4", "euler", "cvodes"}
        Integrator over each interval (default "rk4").
    substeps : int, optional
        Fixed integrator steps per interval (default 1).
    mesh : array_like, shape (N,), optional
        Interval fractions of the horizon.
    controls : {"constant", "linear", "cubic"}, optional
        The control's shape, as for `MultipleShooting`.

    Notes
    -----
    Not stage-wise (no state variables at the nodes), so it cannot run on fatrop.
    """

    name = "ss"
    state_bounds_as_constraints = True
    stagewise_capable = False

    def check_spec(self, spec: ProblemSpec) -> None:
        """Refuse what single shooting cannot hold: ``at="substeps"`` path constraints its
        integrator has no points for (`check_substeps`), and a DAE.
        """
        check_substeps(self, spec)
        if spec.nz:
            raise OCPDefinitionError(
                f"SingleShooting cannot hold a DAE (the model has algebraic states "
                f"{list(spec.model.algebraic_names)}): its states are no variables, so the "
                f"algebraic equations have nowhere to hold; use MultipleShooting or "
                f"DirectCollocation")

    def _transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, Ts: list, gl: Globals) -> tuple:
        if self.controls != "constant":
            return transcribe_shaped(self, spec, nlp, Ts, gl, states=False)
        model, N, tau = spec.model, self.N, self.tau
        hs = self.step_lengths(spec, Ts)
        phi = interval_function(spec, self.integrator, self.substeps)
        x = nlp.variable(model.nx, "x", 0, tau=0.0, label="state", node=0)
        xs = [x]
        us = [nlp.variable(model.nu, "u", k, tau=tau[k], label="control", node=k) for k in range(N)]
        J, Q = 0, []
        for k in range(N):
            x, q = phi(x, us[k], hs[k], gl.t(k), nlp.p, gl.v(k))
            xs.append(x)
            J = J + q[0]
            Q.append(q[1:])
        return ca.horzcat(*xs), ca.horzcat(*us), J, (Q if spec.nE else None)
