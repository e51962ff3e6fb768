"""`GainScheduledLQR`: one LQR gain per node of a plan, picked by nearest state or by time."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_matrix, check_bool
from ..dynamics.model import Model
from ..errors import DimensionError, OCPDefinitionError, SolveError
from .base import as_states, check_model, check_params, check_time, check_weights, solve_care

__all__ = ["GainScheduledLQR", "SCHEDULES"]

SCHEDULES = ("nearest", "time")
#: A node whose gain norm exceeds this many times the median node's is flagged: its
#: linearization is close to uncontrollable (a unicycle at v close to 0: 1632 against 6.9).
GAIN_OUTLIER_RATIO = 20.0


def _plan_arrays(plan: Any, model: Model) -> tuple[NDArray, NDArray, NDArray]:
    """Read and check ``plan.t`` (N+1,), ``plan.x`` (N+1, nx), ``plan.u`` (N, nu)."""
    missing = [a for a in ("t", "x", "u") if not hasattr(plan, a)]
    if missing:
        raise TypeError(
            f"`plan` must have attributes t, x and u (an ocpkit Solution, say); "
            f"{type(plan).__name__} lacks {', '.join(missing)}"
        )
    plan_model = getattr(plan, "model", None)
    if plan_model is not None and hasattr(plan_model, "signature"):
        if plan_model.signature() != model.signature():
            raise OCPDefinitionError(
                f"`plan` was made for another model: its model has signature "
                f"{plan_model.signature()}, `model` has {model.signature()}"
            )
    x = np.asarray(plan.x, dtype=float)
    if x.ndim != 2 or x.shape[1] != model.nx or x.shape[0] < 2:
        raise DimensionError(
            f"`plan.x` must have shape (N+1, {model.nx}) with N >= 1, got shape {x.shape}"
        )
    n = x.shape[0] - 1
    u = as_matrix(plan.u, (n, model.nu), "plan.u")
    t = np.asarray(plan.t, dtype=float).reshape(-1)
    if t.shape != (n + 1,):
        raise DimensionError(f"`plan.t` must have shape ({n + 1},), got shape {t.shape}")
    if not np.all(np.isfinite(x)) or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("`plan.x` must be finite and `plan.t` finite and increasing")
    return t, x, u


class GainScheduledLQR:
    """Track a plan with LQR gains computed at each of its nodes.

    At node ``i`` the continuous dynamics are linearized at ``(x*_i, u*_i)`` and the
    continuous algebraic Riccati equation is solved for ``K_i = R^-1 B_i^T S_i``. The final
    node has no nominal control: it uses the last one, ``u*_N := u*_{N-1}``. At each call a
    node ``j`` is chosen and ``u = u*_j - K_j (x - x*_j)`` is applied, clipped to the model's
    control bounds.

    Parameters
    ----------
    model : Model
    plan : Solution or object with ``t`` (N+1,), ``x`` (N+1, nx), ``u`` (N, nu)
        The nominal trajectory. If it has a ``model``, its signature must match `model`'s.
    Q : array_like, shape (nx, nx)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (nu, nu)
        Control weight, symmetric positive definite.
    schedule : {"nearest", "time"}, optional
        ``"nearest"`` (default, as in the homework): the node whose state is nearest to
        ``x`` in the 2-norm. ``"time"``: the node of the interval holding ``t``,
        ``j = floor((t - t_0) / h)`` clipped to ``0..N``.
    saturate : bool, optional
        Clip controls to the model's control bounds (default True).
    params : array_like, shape (np,), or mapping, optional
        Model parameters for the linearizations.

    Attributes
    ----------
    gains : ndarray, shape (N+1, nu, nx)
        ``K_i``.
    S : ndarray, shape (N+1, nx, nx)
        Riccati solutions (NaN where the solve failed).
    riccati_ok : ndarray of bool, shape (N+1,)
        Whether node ``i`` has its own stabilizing solution. A node without one reuses the
        gain of the nearest node (by index) that has one, with a warning naming it.
    gain_norms : ndarray, shape (N+1,)
        Spectral norms of the gains. A node whose norm exceeds `GAIN_OUTLIER_RATIO` times
        the median is near-singular (close to uncontrollable) and warned about by name.
    x_nominal : ndarray, shape (N+1, nx)
    u_nominal : ndarray, shape (N+1, nu)
        The plan's controls with the last one repeated at the final node.
    t_nominal : ndarray, shape (N+1,)

    Notes
    -----
    The nearest-state rule ignores time, so near a hover it can lock onto one node: on the
    P3 plan, simulating more finely than the plan (``dt = h / 10``, or RK4) in the wind holds
    the vehicle at the start hover, whose node regulates it back, and it never leaves
    (RK4 at dt = 0.01: final error 10.3, against 0.66 with ``schedule="time"``). It works
    in the homework because the simulation steps in lockstep with the plan (``dt = h``,
    Euler), so each step lands next to the following node. ``"time"`` does not stall
    (final error 0.64 to 0.66 for Euler or RK4, ``dt = h`` or ``h / 10``); use it, or
    `TVLQR`, whenever the simulation is not in lockstep with the plan.
    """

    #: Calls accept a stack of states (R, nx): `rollout` passes all rollouts at once.
    vectorized = True

    def __init__(
        self,
        model: Model,
        plan: Any,
        Q: ArrayLike,
        R: ArrayLike,
        schedule: str = "nearest",
        saturate: bool = True,
        *,
        params: ArrayLike | Mapping[str, float] | None = None,
    ) -> None:
        self.model = check_model(model)
        if not isinstance(schedule, str) or schedule not in SCHEDULES:
            raise ValueError(
                f"`schedule` must be one of {', '.join(map(repr, SCHEDULES))}, got {schedule!r}"
            )
        self.t_nominal, self.x_nominal, u = _plan_arrays(plan, model)
        self.Q, self.R = check_weights(Q, R, model.nx, model.nu)
        self.schedule = schedule
        self.saturate = check_bool(saturate, "saturate")
        self.u_lower, self.u_upper = model.control_bounds_arrays()
        self.u_nominal = np.vstack([u, u[-1:]])
        self.gains, self.S, self.riccati_ok = self._design(check_params(params, model))
        self.gain_norms = np.linalg.norm(self.gains, ord=2, axis=(1, 2))
        self._flag_outliers()

    def _flag_outliers(self) -> None:
        median = float(np.median(self.gain_norms))
        bad = np.flatnonzero(self.gain_norms > GAIN_OUTLIER_RATIO * median)
        if bad.size:
            shown = ", ".join(f"node {i} (t = {self.t_nominal[i]:.4g}): {self.gain_norms[i]:.4g}"
                              for i in bad[:5])
            warnings.warn(
                f"GainScheduledLQR: near-singular gains, norm above {GAIN_OUTLIER_RATIO:g} "
                f"times the median {median:.4g}: {shown}"
                + (f" and {bad.size - 5} more" if bad.size > 5 else "")
                + "; the linearization there is close to uncontrollable",
                RuntimeWarning, stacklevel=3)

    def _design(self, params) -> tuple[NDArray, NDArray, NDArray]:
        n1, nx, nu = self.x_nominal.shape[0], self.model.nx, self.model.nu
        gains = np.full((n1, nu, nx), np.nan)
        S = np.full((n1, nx, nx), np.nan)
        ok = np.zeros(n1, dtype=bool)
        for i in range(n1):
            A, B = self.model.linearize(self.x_nominal[i], self.u_nominal[i], p=params)
            try:
                gains[i], S[i], _ = solve_care(A, B, self.Q, self.R)
                ok[i] = True
            except SolveError:
                pass
        good = np.flatnonzero(ok)
        if good.size == 0:
            raise SolveError(
                "the Riccati equation has no stabilizing solution at any node of `plan`"
            )
        for bad in np.flatnonzero(~ok):
            j = int(good[np.argmin(np.abs(good - bad))])
            gains[bad] = gains[j]
            warnings.warn(
                f"GainScheduledLQR: no stabilizing Riccati solution at node {bad} "
                f"(t = {self.t_nominal[bad]:.6g}); node {bad} reuses the gain of node {j}",
                RuntimeWarning,
                stacklevel=3,
            )
        return gains, S, ok

    @property
    def N(self) -> int:
        """Number of plan intervals (the plan has N+1 nodes)."""
        return self.x_nominal.shape[0] - 1

    def node(self, t: float, x: ArrayLike) -> NDArray[np.intp] | int:
        """The scheduled node for time `t` and state `x`.

        Parameters
        ----------
        t : float
            Time [s] (read when scheduling by time).
        x : array_like, shape (nx,) or (R, nx)
            One state, or a stack of R states (read when scheduling by nearest state).

        Returns
        -------
        int, or ndarray of int, shape (R,)
        """
        t = check_time(t)
        X, single = as_states(x, self.model.nx)
        J = self._nodes(t, X)
        return int(J[0]) if single else J

    def _nodes(self, t: float, X: NDArray[np.float64]) -> NDArray[np.intp]:
        if self.schedule == "nearest":
            d2 = ((X[:, None, :] - self.x_nominal[None, :, :]) ** 2).sum(axis=2)
            return np.argmin(d2, axis=1)
        tn = self.t_nominal
        # A small tolerance so that t = k*h accumulated in floating point picks node k.
        tol = 1e-9 * max(1.0, abs(tn[-1]))
        j = int(np.searchsorted(tn, float(t) + tol, side="right")) - 1
        return np.full(X.shape[0], min(max(j, 0), self.N), dtype=np.intp)

    def __call__(self, t: float, x: ArrayLike) -> NDArray[np.float64]:
        """The control at time `t` and state `x`.

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like, shape (nx,) or (R, nx)
            One state, or a stack of R states.

        Returns
        -------
        u : ndarray, shape (nu,) or (R, nu)
        """
        t = check_time(t)
        X, single = as_states(x, self.model.nx)
        J = self._nodes(t, X)
        dX = X - self.x_nominal[J]
        U = self.u_nominal[J] - np.einsum("rij,rj->ri", self.gains[J], dX)
        if self.saturate:
            U = np.clip(U, self.u_lower, self.u_upper)
        return U[0] if single else U

    def __repr__(self) -> str:
        return (
            f"GainScheduledLQR(model={self.model.name}, N={self.N}, schedule={self.schedule!r}, "
            f"saturate={self.saturate}, failed_nodes={np.flatnonzero(~self.riccati_ok).tolist()})"
        )
