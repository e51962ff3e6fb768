"""`ProblemSpec`: the statement as a transcription sees it, symbolic functions and no numbers."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["ProblemSpec"]


@dataclass
class ProblemSpec:
    """What an OCP hands to a transcription: symbolic functions and structure, no values.

    Attributes
    ----------
    model : Model
    p : casadi.SX, shape (n_par, 1)
        The OCP's parameters.
    p_model : casadi.DM or casadi.SX
        The model's parameter values (an expression of ``p`` and ``v`` where an OCP
        parameter or design variable replaces one).
    running : casadi.Function or None
        ``L(x, u, t, p, v) -> scalar``.
    terminal : casadi.Function or None
        ``M(xf, tf, x0, E, p, v) -> scalar``.
    path : casadi.Function or None
        ``G(x, u, t, p, v) -> g`` with bounds `path_lb`, `path_ub` and flags `path_eq`.
    final : casadi.Function or None
        ``H(xf, tf, x0, E, p, v) -> h`` with `final_lb`, `final_ub`, `final_eq` (the
        final and the boundary constraints).
    initial_idx, final_idx : tuple of int
        States fixed at the start and at the end (values are set at solve time).
    bounded_idx : tuple of int
        States with a finite bound (values are set at solve time).
    free_time : bool
    tf_fixed : float or None
        The final time of a fixed horizon.
    v : casadi.SX, shape (nv, 1)
        The design variables (`OCP.variable`).
    dynamics : casadi.Function or None
        ``F(x, u, p, v) -> xdot``: the model with its replaced parameters (SX, or MX for
        a model with no SX form); None for a DAE, whose ``dynamics_z(x, z, u, p, v)`` and
        ``alg(x, z, u, p, v)`` the transcriptions place with the algebraic states.
    integrand : casadi.Function or None
        ``Q(x, u, t, p, v) -> (nE,)``: the integrands of `OCP.integral`.
    uses_time, uses_x0 : bool
        Whether a running term reads ``t``; whether a final term reads ``x0`` (then a
        stage-wise solver carries a copy of it).
    variable_layout : tuple of (str, int)
        Design variable names and sizes, in the order of ``v``.
    tf_param : int or None
        For a `ParametricTime` horizon, the index in ``p`` of the parameter that is the
        final time (then `tf_fixed` is None and `free_time` False).
    path_at_initial : bool
        Whether path constraints hold at node 0 too (False for a measured initial state,
        as `ocpkit.controllers.MPC` builds it).
    """

    model: Any
    p: ca.SX
    p_model: ca.DM
    running: ca.Function | None
    terminal: ca.Function | None
    path: ca.Function | None
    path_lb: np.ndarray
    path_ub: np.ndarray
    path_eq: np.ndarray
    final: ca.Function | None
    final_lb: np.ndarray
    final_ub: np.ndarray
    final_eq: np.ndarray
    initial_idx: tuple[int, ...]
    final_idx: tuple[int, ...]
    bounded_idx: tuple[int, ...]
    free_time: bool
    tf_fixed: float | None
    v: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    dynamics: ca.Function | None = None
    integrand: ca.Function | None = None
    uses_time: bool = False
    uses_x0: bool = False
    variable_layout: tuple = ()
    n_boundary: int = 0  # the last rows of `final` are boundary constraints
    #: A DAE model's ``F(x, z, u, p, v) -> xdot`` and ``A(x, z, u, p, v) -> residual``.
    dynamics_z: ca.Function | None = None
    alg: ca.Function | None = None
    path_at_initial: bool = True
    tf_param: int | None = None
    #: Rows of `path` that hold between the nodes too (``subject_to_path(at="substeps")``).
    path_substeps: tuple = ()

    @property
    def mx(self) -> bool:
        """Whether the dynamics are an MX function (the NLP is then assembled in MX)."""
        return self.dynamics is not None and not self.dynamics.is_a("SXFunction")

    @property
    def nz(self) -> int:
        """Number of algebraic states."""
        return 0 if self.alg is None else int(self.alg.numel_out(0))

    @property
    def nE(self) -> int:
        """Number of integrals."""
        return 0 if self.integrand is None else int(self.integrand.numel_out(0))

    def L(self, x, u, t=0.0, p=None, v=None):
        """The running cost at ``(x, u, t)`` (0 without one); `p`, `v` default to the symbols."""
        if self.running is None:
            return ca.SX(0)
        return self.running(x, u, t, self.p if p is None else p, self.v if v is None else v)

    def quadrature(self, x, u, t, p, v):
        """``[L; integrands]`` at one point, shape (1 + nE, 1)."""
        L = self.running(x, u, t, p, v) if self.running is not None else 0
        if self.integrand is None:
            return L
        return ca.vertcat(L, self.integrand(x, u, t, p, v))
