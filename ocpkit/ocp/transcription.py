"""The `Transcription` strategy base: what every transcription shares.

A transcription turns a `ProblemSpec` (the OCP's functions, with no numbers) into an NLP
through `NLPBuilder`. The base class does the parts that do not depend on the method: the
time grid, a free final time, boundary conditions, path constraints at the nodes, the
terminal cost. A concrete transcription implements one hook, `_transcribe`, and is
otherwise data (its constructor arguments).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_int
from ..errors import OCPDefinitionError
from .nlp import PRIO_DYNAMICS, PRIO_FINAL, PRIO_INITIAL, PRIO_PATH, NLPBuilder

__all__ = ["Transcription", "ProblemSpec", "check_mesh"]


@dataclass
class ProblemSpec:
    """What an OCP hands to a transcription: symbolic functions and structure, no values.

    Attributes
    ----------
    model : Model
    p : casadi.SX, shape (n_par, 1)
        The OCP's parameters.
    p_model : casadi.DM
        The model's parameter values.
    running : casadi.Function or None
        ``L(x, u, p) -> scalar``.
    terminal : casadi.Function or None
        ``M(xf, tf, p) -> scalar``.
    path : casadi.Function or None
        ``G(x, u, p) -> g`` with bounds `path_lb`, `path_ub` and flags `path_eq`.
    final : casadi.Function or None
        ``H(xf, tf, p) -> h`` with `final_lb`, `final_ub`, `final_eq`.
    initial_idx, final_idx : tuple of int
        States fixed at the start and at the end (values are set at solve time).
    bounded_idx : tuple of int
        States with a finite bound (values are set at solve time).
    free_time : bool
    tf_fixed : float or None
        The final time of a fixed horizon.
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

    def L(self, x, u):
        return self.running(x, u, self.p) if self.running is not None else ca.SX(0)


def check_mesh(mesh: ArrayLike | None, N: int) -> NDArray[np.float64]:
    """Interval fractions, shape (N,), positive and summing to 1 (uniform when None)."""
    if mesh is None:
        return np.full(N, 1.0 / N)
    if isinstance(mesh, (str, bytes)):
        raise OCPDefinitionError(f"`mesh` must be {N} interval fractions, got {mesh!r}")
    try:
        m = np.asarray(mesh, dtype=float)
    except (TypeError, ValueError):
        raise OCPDefinitionError(f"`mesh` must be {N} numeric fractions, got {mesh!r}") from None
    if m.shape != (N,):
        raise OCPDefinitionError(f"`mesh` must have shape ({N},) (one fraction per interval), got {m.shape}")
    if not np.all(np.isfinite(m)) or np.any(m <= 0):
        raise OCPDefinitionError("`mesh` fractions must be finite and > 0")
    if abs(m.sum() - 1.0) > 1e-9:
        raise OCPDefinitionError(f"`mesh` fractions must sum to 1, got {m.sum():.12g}")
    return m


class Transcription:
    """Base class of transcriptions.

    Contract of a concrete transcription:

    1. It is a small value object: its constructor stores and checks its settings (``N``,
       ``mesh``, method settings) and `key` returns them as a hashable tuple; two equal keys
       give the same NLP, so an OCP caches one NLP per key.
    2. It implements ``_transcribe(spec, nlp, tf, h)``, which declares the decision variables
       (through ``nlp.variable``, tagged with their stage and their position ``tau`` in the
       horizon), the dynamics constraints (stage ``k``, priority ``PRIO_DYNAMICS``), and
       returns ``(X, U, J)``: the states at the N+1 nodes (SX, shape (nx, N+1)), the controls
       of the N intervals (shape (nu, N)) and the running cost (a scalar).
    3. Everything else (free final time, boundary conditions, path constraints at the
       nodes, terminal cost) is done by `transcribe` in this base class.
    """

    name = "transcription"

    #: Whether node states are expressions, not variables, so that state bounds must be
    #: constraint rows (single shooting).
    state_bounds_as_constraints = False
    #: Whether the NLP can be laid out stage by stage (for fatrop).
    stagewise_capable = True

    @property
    def needs_mx(self) -> bool:
        """Whether the NLP must be assembled in MX (it calls a function with no SX form)."""
        return False

    def __init__(self, N: int, mesh: ArrayLike | None = None) -> None:
        self.N = check_int(N, "N", 1)
        self.mesh = check_mesh(mesh, self.N)

    def solver_defaults(self, solver: str) -> dict:
        """Solver options this transcription suggests (the user's options override them)."""
        return {}

    def key(self) -> tuple:
        """Hashable settings that determine the NLP."""
        return (type(self).__name__, self.N, tuple(self.mesh.tolist()))

    @property
    def tau(self) -> NDArray[np.float64]:
        """Node positions as fractions of the horizon, shape (N+1,)."""
        return np.concatenate([[0.0], np.cumsum(self.mesh)])

    def __repr__(self) -> str:
        return f"{type(self).__name__}(N={self.N})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Transcription) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())

    # -- the shared part ------------------------------------------------------------------
    def transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, *, stagewise: bool) -> tuple:
        """Build the NLP of `spec` into `nlp`; return ``(X, U, tf)`` as SX expressions."""
        N = self.N
        if spec.free_time:
            if stagewise:
                # fatrop: the final time as a state with zero dynamics, T_{k+1} = T_k.
                Ts = [nlp.variable(1, "tf", k, tau=self.tau[k], label="final time", node=k)
                      for k in range(N + 1)]
            else:
                T = nlp.variable(1, "tf", 0, label="final time")
                Ts = [T] * (N + 1)
        else:
            Ts = [None] * (N + 1)
        X, U, J = self._transcribe(spec, nlp, Ts)
        if spec.free_time and stagewise:
            # Declared after the states' gap constraints: fatrop wants the stage's gap rows
            # in the order of the stage's states (x_k, then T_k).
            T_row = ca.horzcat(*Ts)
            gaps = ca.horzsplit(T_row[:, 1:] - T_row[:, :-1])
            for k in range(N):
                nlp.constrain(gaps[k], 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                              labels=[f"final time continuity at interval {k}"])
        tf = Ts[-1] if spec.free_time else nlp.sym(spec.tf_fixed)
        names = spec.model.state_names
        if spec.initial_idx:
            idx = list(spec.initial_idx)
            nlp.constrain(X[idx, 0], 0.0, 0.0, stage=0, prio=PRIO_INITIAL,
                          labels=[f"initial state {names[i]}" for i in idx],
                          source=("initial", idx))
        if self.state_bounds_as_constraints and spec.bounded_idx:
            idx = list(spec.bounded_idx)
            for k in range(1, N + 1):
                nlp.constrain(X[idx, k], -np.inf, np.inf, stage=k, prio=PRIO_PATH,
                              labels=[f"bound on state {names[i]} at node {k}" for i in idx],
                              source=("state_bounds", idx))
        if spec.path is not None:
            m = spec.path_lb.size
            U_nodes = ca.horzcat(U, U[:, N - 1])  # the last node takes the last control
            if isinstance(X, ca.SX):  # every node in one symbolic call
                values = ca.horzsplit(spec.path.map(N + 1)(X, U_nodes, nlp.p))
            else:
                values = [spec.path(X[:, k], U_nodes[:, k], nlp.p) for k in range(N + 1)]
            for k in range(N + 1):
                nlp.constrain(values[k], spec.path_lb, spec.path_ub,
                              equality=spec.path_eq, stage=k, prio=PRIO_PATH,
                              labels=[f"path constraint {i} at node {k}" for i in range(m)])
        if spec.final_idx:
            idx = list(spec.final_idx)
            nlp.constrain(X[idx, N], 0.0, 0.0, stage=N, prio=PRIO_FINAL,
                          labels=[f"final state {names[i]}" for i in idx],
                          source=("final", idx))
        tf_expr = tf
        if spec.final is not None:
            m = spec.final_lb.size
            nlp.constrain(spec.final(X[:, N], tf_expr, nlp.p), spec.final_lb, spec.final_ub,
                          equality=spec.final_eq, stage=N, prio=PRIO_FINAL,
                          labels=[f"final constraint {i}" for i in range(m)])
        nlp.add_objective(J)
        if spec.terminal is not None:
            nlp.add_objective(spec.terminal(X[:, N], tf_expr, nlp.p))
        return X, U, tf_expr

    def step_lengths(self, spec: ProblemSpec, Ts: list) -> list:
        """Interval lengths ``h_k`` as SX (free time) or floats."""
        if Ts[0] is None:
            return [float(spec.tf_fixed) * m for m in self.mesh]
        if Ts[0] is Ts[-1]:  # one final time for the whole horizon: one product
            return ca.horzsplit(Ts[0] * ca.DM(self.mesh).T)
        return ca.horzsplit(ca.horzcat(*Ts[:-1]) * ca.DM(self.mesh).T)

    # -- the hook -------------------------------------------------------------------------
    def _transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, Ts: list) -> tuple:
        raise NotImplementedError
