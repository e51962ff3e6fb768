"""`TVLQR`: time-varying LQR along a plan, from the Riccati differential equation.

Along the plan ``(x*(t), u*(t))`` the dynamics are linearized, ``A(t), B(t)``, and

    -dS/dt = A' S + S A - S B R^-1 B' S + Q,    S(t_f) = Q_f,

is integrated backward (`scipy.integrate.solve_ivp`, one call per plan interval, since
``u*`` jumps at the nodes). The feedback is ``u = u*(t) - K(t) (x - x*(t))`` with
``K = R^-1 B' S``, computed on a grid and interpolated linearly in time; past the end of
the plan the final gain and state hold.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from .._casadi.fastcall import BufferedCall
from .._validation import MAX_STEPS, as_matrix, check_bool, check_int, check_positive
from ..dynamics.model import Model
from ..errors import SolveError
from .base import as_states, check_model, check_params, check_time, check_weights
from .scheduled import _plan_arrays

__all__ = ["TVLQR"]


def _check_terminal_weight(Qf: ArrayLike, nx: int) -> NDArray[np.float64]:
    """`Qf` as a symmetric positive semidefinite (nx, nx) matrix, errors naming `Qf`."""
    Qf = as_matrix(Qf, (nx, nx), "Qf")
    scale = max(1.0, float(np.abs(Qf).max()))
    asym = float(np.abs(Qf - Qf.T).max())
    if asym > 1e-10 * scale:
        raise ValueError(f"`Qf` must be symmetric, got max |Qf - Qf.T| = {asym:.3g}")
    q_min = float(np.linalg.eigvalsh(Qf).min())
    if q_min < -1e-10 * scale:
        raise ValueError(f"`Qf` must be positive semidefinite, got smallest eigenvalue {q_min:.3g}")
    return Qf


class TVLQR:
    """Time-varying LQR tracking of a plan.

    Parameters
    ----------
    model : Model
    plan : Solution or object with ``t`` (N+1,), ``x`` (N+1, nx), ``u`` (N, nu)
        The nominal trajectory: states linear between the nodes, controls held over each
        interval (as multiple shooting with Euler or RK4 plans them).
    Q : array_like, shape (nx, nx)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (nu, nu)
        Control weight, symmetric positive definite.
    Qf : array_like, shape (nx, nx), optional
        Terminal weight ``S(t_f)``; default `Q`.
    grid : int, optional
        Gain samples per plan interval (default 10), interpolated linearly in time.
    saturate : bool, optional
        Clip controls to the model's control bounds (default True).
    params : array_like, shape (np,), or mapping, optional
        Model parameters for the linearizations.
    rtol, atol : float, optional
        Tolerances of the backward integration (default 1e-8, 1e-10).

    Attributes
    ----------
    t_grid : ndarray, shape (N*grid+1,)
    S : ndarray, shape (N*grid+1, nx, nx)
        Riccati solution on the grid.
    gains : ndarray, shape (N*grid+1, nu, nx)
        ``K(t) = R^-1 B(t)' S(t)`` on the grid.

    Raises
    ------
    SolveError
        The Riccati solution blows up (not finite) along the plan.
    """

    #: Calls accept a stack of states (R, nx).
    vectorized = True

    def __init__(
        self,
        model: Model,
        plan: Any,
        Q: ArrayLike,
        R: ArrayLike,
        Qf: ArrayLike | None = None,
        *,
        grid: int = 10,
        saturate: bool = True,
        params: ArrayLike | Mapping[str, float] | None = None,
        rtol: float = 1e-8,
        atol: float = 1e-10,
    ) -> None:
        self.model = check_model(model, controls=True)
        self.t_nominal, self.x_nominal, self.u_nominal = _plan_arrays(plan, model)
        self.Q, self.R = check_weights(Q, R, model.nx, model.nu)
        self.Qf = self.Q.copy() if Qf is None else _check_terminal_weight(Qf, model.nx)
        self.grid = check_int(grid, "grid", 1, MAX_STEPS)
        points = self.u_nominal.shape[0] * self.grid * model.nx ** 2
        if points > MAX_STEPS:  # S and the gains: (N*grid+1, nx, nx) numbers each
            raise ValueError(
                f"`grid` x intervals x nx**2 must be <= {MAX_STEPS:,} Riccati values, got "
                f"{self.grid:,} x {self.u_nominal.shape[0]:,} x {model.nx ** 2:,} = {points:,}")
        self.saturate = check_bool(saturate, "saturate")
        rtol, atol = check_positive(rtol, "rtol"), check_positive(atol, "atol")
        self.u_lower, self.u_upper = model.control_bounds_arrays()
        # The model's AD Jacobians called through a buffer: a backward integration evaluates
        # them thousands of times (0.27 ms a call through `Model.linearize`'s checks).
        pv, dv = model._pd(check_params(params, model), None)
        self._pd = (np.asarray(pv, dtype=float).reshape(-1),
                    np.asarray(dv, dtype=float).reshape(-1))
        syms = [ca.SX.sym(n, model._jac.sparsity_in(i)) for i, n in enumerate("xupd")]
        dense = ca.Function("tvlqr_jac", syms, [ca.densify(e) for e in model._jac(*syms)],
                            list("xupd"), ["A", "B"])
        self._jac = BufferedCall(dense)
        self.t_grid, self.S, self.gains = self._integrate(rtol, atol)

    def _linearization(self, t: float, k: int):
        tn, xn = self.t_nominal, self.x_nominal
        s = (t - tn[k]) / (tn[k + 1] - tn[k])
        x = (1 - s) * xn[k] + s * xn[k + 1]
        names = self._jac.names_in
        out, _ = self._jac(dict(zip(names, (x, self.u_nominal[k], *self._pd))))
        nx, nu = self.model.nx, self.model.nu
        A, B = (out[n] for n in self._jac.names_out)
        return A.reshape(nx, nx, order="F"), B.reshape(nx, nu, order="F")

    def _integrate(self, rtol: float, atol: float):
        nx, N, G = self.model.nx, self.u_nominal.shape[0], self.grid
        Rinv = np.linalg.inv(self.R)
        tn = self.t_nominal
        t_grid = np.concatenate([np.linspace(tn[k], tn[k + 1], G + 1)[:-1] for k in range(N)]
                                + [tn[-1:]])
        S = np.empty((N * G + 1, nx, nx))
        K = np.empty((N * G + 1, self.model.nu, nx))
        S_end = self.Qf
        S[-1] = S_end
        K[-1] = Rinv @ self._linearization(tn[-1], N - 1)[1].T @ S_end
        for k in range(N - 1, -1, -1):
            def rhs(t, s, k=k):
                A, B = self._linearization(t, k)
                Sm = s.reshape(nx, nx)
                dS = -(A.T @ Sm + Sm @ A - Sm @ B @ Rinv @ B.T @ Sm + self.Q)
                return 0.5 * (dS + dS.T).ravel()

            ts = t_grid[k * G:(k + 1) * G + 1]
            sol = solve_ivp(rhs, (ts[-1], ts[0]), S_end.ravel(), t_eval=ts[::-1],
                            rtol=rtol, atol=atol, method="RK45")
            if not sol.success or not np.all(np.isfinite(sol.y)):
                raise SolveError(f"TVLQR: the Riccati equation could not be integrated over "
                                 f"interval {k} ({sol.message})")
            Ys = sol.y.T[::-1].reshape(-1, nx, nx)  # at ts, forward order
            for j in range(G):
                i = k * G + j
                S[i] = 0.5 * (Ys[j] + Ys[j].T)
                K[i] = Rinv @ self._linearization(ts[j], k)[1].T @ S[i]
            S_end = S[k * G]
        return t_grid, S, K

    @property
    def N(self) -> int:
        """Number of plan intervals."""
        return self.u_nominal.shape[0]

    def gain(self, t: float) -> NDArray[np.float64]:
        """``K(t)``, shape (nu, nx), interpolated on the grid (held outside the plan)."""
        tg = self.t_grid
        t = min(max(check_time(t), tg[0]), tg[-1])
        i = int(np.clip(np.searchsorted(tg, t, side="right") - 1, 0, tg.size - 2))
        a = (t - tg[i]) / (tg[i + 1] - tg[i])
        return (1 - a) * self.gains[i] + a * self.gains[i + 1]

    def nominal(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(x*(t), u*(t))``: states linear between nodes, controls held, ends held."""
        tn = self.t_nominal
        t = min(max(check_time(t), tn[0]), tn[-1])
        tol = 1e-9 * max(1.0, abs(tn[-1]))
        k = int(np.clip(np.searchsorted(tn, t + tol, side="right") - 1, 0, self.N - 1))
        x = np.array([np.interp(t, tn, self.x_nominal[:, i]) for i in range(self.model.nx)])
        return x, self.u_nominal[k]

    def __call__(self, t: float, x: ArrayLike) -> NDArray[np.float64]:
        """The control at time `t` and state `x`.

        Parameters
        ----------
        t : float
            Time [s] along the plan.
        x : array_like, shape (nx,) or (R, nx)
            One state, or a stack of R states.

        Returns
        -------
        u : ndarray, shape (nu,) or (R, nu)
        """
        t = check_time(t)
        X, single = as_states(x, self.model.nx)
        xs, us = self.nominal(t)
        U = us - (X - xs) @ self.gain(t).T
        if self.saturate:
            U = np.clip(U, self.u_lower, self.u_upper)
        return U[0] if single else U

    def __repr__(self) -> str:
        return f"TVLQR(model={self.model.name}, N={self.N}, grid={self.grid})"
