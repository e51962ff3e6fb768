"""`LQR`: infinite-horizon LQR about one operating point of a model's AD linearization.

Continuous time by default (`control.lqr`); with ``discrete=True`` the discrete-time LQR
(`control.dlqr`) of the linearization's exact zero-order-hold discretization at a step `dt`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from .._validation import as_vector, check_bool, check_positive
from ..dynamics.model import Model
from .base import (
    as_states,
    check_model,
    check_params,
    check_time,
    check_weights,
    solve_care,
    solve_dare,
)

__all__ = ["LQR", "zoh_discretize"]


class LQR:
    """Linear-quadratic regulator ``u = u_ref - K (x - x_ref)``.

    The gain comes from `control.lqr` on ``(A, B) = model.linearize(x_ref, u_ref)``: it
    minimizes ``integral (dx' Q dx + du' R du) dt`` for the linearized dynamics.

    Parameters
    ----------
    model : Model
    x_ref : array_like, shape (nx,)
        Operating-point state.
    u_ref : array_like, shape (nu,)
        Operating-point control (the feedforward).
    Q : array_like, shape (nx, nx)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (nu, nu)
        Control weight, symmetric positive definite.
    params : array_like, shape (np,), or mapping, optional
        Model parameters for the linearization; the model's values when omitted.
    saturate : bool, optional
        Clip the control to the model's control bounds (default True).
    discrete : bool, optional
        Discrete-time LQR (default False): the gain of `control.dlqr` on the exact
        zero-order-hold discretization ``(Ad, Bd)`` of ``(A, B)`` at step `dt`; it minimizes
        ``sum_k (dx_k' Q dx_k + du_k' R du_k)`` (weights per step) for a controller that
        holds its control over each step of a sampled loop.
    dt : float, optional
        The sampling step [s]; required with ``discrete=True``.

    Attributes
    ----------
    K : ndarray, shape (nu, nx)
        Feedback gain ``R^-1 B^T S``.
    S : ndarray, shape (nx, nx)
        Riccati solution; ``dx0' S dx0`` is the optimal cost of the linear problem.
    E : ndarray, shape (nx,)
        Closed-loop eigenvalues of ``A - B K`` (discrete: of ``Ad - Bd K``, inside the unit
        circle).
    A : ndarray, shape (nx, nx)
    B : ndarray, shape (nx, nu)
    Ad, Bd : ndarray, shapes (nx, nx), (nx, nu), or None
        The exact discretization (``discrete=True`` only).

    Raises
    ------
    DimensionError, ValueError
        Bad shapes or weights (before any linearization).
    SolveError
        The Riccati equation has no stabilizing solution at this operating point.

    Examples
    --------
    >>> import numpy as np
    >>> from ocpkit.dynamics import PlanarQuadrotor
    >>> quad = PlanarQuadrotor()
    >>> uh = quad.hover_thrust
    >>> lqr = LQR(quad, [0, 0, 5, 0, 0, 0], [uh, uh], np.eye(6), np.eye(2))
    >>> lqr.K.shape
    (2, 6)
    """

    #: Calls accept a stack of states (R, nx): `rollout` passes all rollouts at once.
    vectorized = True

    def __init__(
        self,
        model: Model,
        x_ref: ArrayLike,
        u_ref: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        *,
        params: ArrayLike | Mapping[str, float] | None = None,
        saturate: bool = True,
        discrete: bool = False,
        dt: float | None = None,
    ) -> None:
        self.model = check_model(model, controls=True)
        self.x_ref = as_vector(x_ref, model.nx, "x_ref")
        self.u_ref = as_vector(u_ref, model.nu, "u_ref")
        self.Q, self.R = check_weights(Q, R, model.nx, model.nu)
        self.saturate = check_bool(saturate, "saturate")
        self.u_lower, self.u_upper = model.control_bounds_arrays()
        self.discrete = check_bool(discrete, "discrete")
        if self.discrete and dt is None:
            raise ValueError("`dt` (the sampling step) is required with `discrete=True`")
        if not self.discrete and dt is not None:
            raise ValueError("`dt` only applies with `discrete=True`")
        self.dt = None if dt is None else check_positive(dt, "dt")
        self.A, self.B = model.linearize(self.x_ref, self.u_ref, p=check_params(params, model))
        self.Ad = self.Bd = None
        if self.discrete:
            assert self.dt is not None  # required with `discrete=True`, checked above
            self.Ad, self.Bd = zoh_discretize(self.A, self.B, self.dt)
            self.K, self.S, self.E = solve_dare(self.Ad, self.Bd, self.Q, self.R)
        else:
            self.K, self.S, self.E = solve_care(self.A, self.B, self.Q, self.R)

    def __call__(self, t: float, x: ArrayLike) -> NDArray[np.float64]:
        """The control at state `x`.

        Parameters
        ----------
        t : float
            Time (unused: the law is time-invariant).
        x : array_like, shape (nx,) or (R, nx)
            One state, or a stack of R states.

        Returns
        -------
        u : ndarray, shape (nu,) or (R, nu)
        """
        check_time(t)
        X, single = as_states(x, self.model.nx)
        U = self.u_ref - (X - self.x_ref) @ self.K.T
        if self.saturate:
            U = np.clip(U, self.u_lower, self.u_upper)
        return U[0] if single else U

    def cost_to_go(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """The linear problem's optimal cost ``(x - x_ref)' S (x - x_ref)``.

        Parameters
        ----------
        x : array_like, shape (nx,) or (R, nx)
            One state, or a stack of R states.

        Returns
        -------
        float, or ndarray of shape (R,)
        """
        X, single = as_states(x, self.model.nx)
        dX = X - self.x_ref
        V = np.einsum("ri,ij,rj->r", dX, self.S, dX)
        return float(V[0]) if single else V

    def __repr__(self) -> str:
        return (
            f"LQR(model={self.model.name}, x_ref={self.x_ref.tolist()}, "
            f"u_ref={self.u_ref.tolist()}, saturate={self.saturate}"
            + (f", discrete=True, dt={self.dt:g})" if self.discrete else ")")
        )


def zoh_discretize(A: NDArray[np.float64], B: NDArray[np.float64],
                   dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretization: ``Ad = e^{A dt}``, ``Bd = int_0^dt e^{A s} ds B``.

    Parameters
    ----------
    A : ndarray, shape (nx, nx)
        State matrix of ``xdot = A x + B u``.
    B : ndarray, shape (nx, nu)
        Input matrix.
    dt : float
        Sampling time, > 0.

    Returns
    -------
    Ad : ndarray, shape (nx, nx)
    Bd : ndarray, shape (nx, nu)
    """
    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx], M[:nx, nx:] = A, B
    E = expm(M * dt)
    return E[:nx, :nx], E[:nx, nx:]
