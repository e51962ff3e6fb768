"""The `Controller` protocol and the checks and Riccati solve shared by the LQR controllers.

A controller is anything callable as ``u = controller(t, x)``: a state of shape (nx,) gives a
control of shape (nu,), a stack of states of shape (R, nx) gives controls of shape (R, nu).
`simulate` and `ocpkit.dynamics.rollout` accept any such callable.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import as_matrix, as_vector, check_name
from ..dynamics.model import Model
from ..errors import DimensionError, OCPDefinitionError, SolveError

__all__ = ["Controller", "check_weights", "solve_care", "solve_dare"]


@runtime_checkable
class Controller(Protocol):
    """A state-feedback law ``u = controller(t, x)``.

    Contract:

    1. ``t`` is a float (the time), ``x`` an array of shape (nx,) or (R, nx).
    2. The return value has shape (nu,) for a single state and (R, nu) for a stack; row ``r``
       depends only on row ``r`` of ``x``.
    3. A call does not change the controller, so a controller can be reused across
       simulations, unless the controller has a method ``reset()``: a *stateful*
       controller (`MPC`: its warm start and held control) may keep state between calls,
       and `simulate` and `ocpkit.dynamics.rollout` call ``reset()`` before every run.
       A stateful controller follows one trajectory: given a stack of several states
       (R, nx) it raises `DimensionError`, and `rollout` refuses it for ``n_rollouts > 1``.
    """

    def __call__(self, t: float, x: ArrayLike) -> NDArray[np.float64]:
        """The control at time `t` for state `x`, shape (nu,) or (R, nu) (rules 1-3)."""


def check_model(model: object, controls: bool = False) -> Model:
    """Return `model` if it is an ocpkit `Model`, or raise `TypeError` naming it.

    With ``controls=True`` a model with no controls is refused (`OCPDefinitionError`): a
    feedback law needs something to act on.
    """
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be an ocpkit Model, got {type(model).__name__}")
    if controls and model.nu == 0:
        raise OCPDefinitionError(
            f"`model` {model.name!r} has no controls (nu = 0): a controller needs at least "
            "one; solve it as an OCP (design variables, initial states, the horizon)")
    return model


def check_weights(
    Q: ArrayLike, R: ArrayLike, nx: int, nu: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate LQR weights: `Q` (nx, nx) symmetric positive semidefinite, `R` (nu, nu)
    symmetric positive definite.

    Returns
    -------
    Q : ndarray, shape (nx, nx)
    R : ndarray, shape (nu, nu)

    Raises
    ------
    DimensionError
        A weight has the wrong shape (a 1-D `R` is not taken as a diagonal: pass
        ``np.diag(r)``).
    ValueError
        A weight is not symmetric, `Q` has a negative eigenvalue or `R` a non-positive one.
    """
    Q = as_matrix(Q, (nx, nx), "Q")
    R = as_matrix(R, (nu, nu), "R")
    for name, W in (("Q", Q), ("R", R)):
        scale = max(1.0, float(np.abs(W).max()))
        asym = float(np.abs(W - W.T).max())
        if asym > 1e-10 * scale:
            raise ValueError(
                f"`{name}` must be symmetric, got max |{name} - {name}.T| = {asym:.3g}"
            )
    q_min = float(np.linalg.eigvalsh(Q).min())
    if q_min < -1e-10 * max(1.0, float(np.abs(Q).max())):
        raise ValueError(
            f"`Q` must be positive semidefinite, got smallest eigenvalue {q_min:.3g}"
        )
    r_min = float(np.linalg.eigvalsh(R).min())
    if r_min <= 1e-12 * max(1.0, float(np.abs(R).max())):
        raise ValueError(f"`R` must be positive definite, got smallest eigenvalue {r_min:.3g}")
    return Q, R


def solve_care(
    A: NDArray[np.float64], B: NDArray[np.float64], Q: NDArray[np.float64], R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.complex128]]:
    """Infinite-horizon continuous-time LQR gain by `control.lqr`.

    Parameters
    ----------
    A : ndarray, shape (nx, nx)
        State matrix of ``xdot = A x + B u``.
    B : ndarray, shape (nx, nu)
        Input matrix.
    Q : ndarray, shape (nx, nx)
        State weight, symmetric positive semi-definite.
    R : ndarray, shape (nu, nu)
        Control weight, symmetric positive definite.

    Returns
    -------
    K : ndarray, shape (nu, nx)
        ``R^-1 B^T S``.
    S : ndarray, shape (nx, nx)
        The stabilizing solution of the algebraic Riccati equation.
    E : ndarray, shape (nx,)
        Eigenvalues of ``A - B K``.

    Raises
    ------
    SolveError
        The Riccati equation has no stabilizing solution (``(A, B)`` not stabilizable, or
        ``(Q, A)`` with an unobservable mode on the imaginary axis).
    """
    return _stabilizing_gain(control.lqr, (A, B, Q, R), "the Riccati equation",
                             lambda E: not np.max(E.real) >= 0)


def solve_dare(
    Ad: NDArray[np.float64], Bd: NDArray[np.float64], Q: NDArray[np.float64], R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.complex128]]:
    """Infinite-horizon discrete-time LQR gain by `control.dlqr`.

    Parameters
    ----------
    Ad : ndarray, shape (nx, nx)
        State matrix of ``x_{k+1} = Ad x_k + Bd u_k``.
    Bd : ndarray, shape (nx, nu)
        Input matrix.
    Q : ndarray, shape (nx, nx)
        State weight, symmetric positive semi-definite.
    R : ndarray, shape (nu, nu)
        Control weight, symmetric positive definite.

    Returns
    -------
    K : ndarray, shape (nu, nx)
        ``(R + Bd' S Bd)^-1 Bd' S Ad``.
    S : ndarray, shape (nx, nx)
    E : ndarray, shape (nx,)
        Eigenvalues of ``Ad - Bd K``.

    Raises
    ------
    SolveError
        No stabilizing solution (a closed-loop eigenvalue on or outside the unit circle).
    """
    return _stabilizing_gain(control.dlqr, (Ad, Bd, Q, R), "the discrete Riccati equation",
                             lambda E: not np.max(np.abs(E)) >= 1)


def _stabilizing_gain(solve, args: tuple, what: str, stable) -> tuple:
    """``K, S, E`` from python-control's `solve` (``lqr`` or ``dlqr``) on `args`, or
    `SolveError` naming `what` when it fails, returns non-finite numbers, or its closed
    loop is not `stable` (a predicate on the eigenvalues ``E``).
    """
    try:
        K, S, E = solve(*args)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        raise SolveError(f"{what} has no stabilizing solution: {exc}") from exc
    K, S, E = np.asarray(K, dtype=float), np.asarray(S, dtype=float), np.asarray(E).reshape(-1)
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(S))) or not stable(E):
        raise SolveError(f"{what} has no stabilizing solution: closed-loop eigenvalues "
                         f"{np.round(E, 6).tolist()}")
    return K, S, E


def as_states(x: ArrayLike, nx: int) -> tuple[NDArray[np.float64], bool]:
    """Return `x` as a stack (R, nx) and whether it was a single state (nx,).

    A NaN or inf state is an error (a controller fed one would return NaN controls).
    """
    try:
        X = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(f"`x` must be a numeric state of shape ({nx},), got {x!r}") from None
    if X.ndim == 1 and X.shape[0] == nx:
        single, X = True, X[None, :]
    elif X.ndim == 2 and X.shape[1] == nx:
        single = False
    else:
        raise DimensionError(f"`x` must have shape ({nx},) or (R, {nx}), got shape {X.shape}")
    if not np.isfinite(X).all():
        raise DimensionError(
            f"`x` must be finite, got {X[~np.isfinite(X).all(axis=1)][0].tolist()}")
    return X, single


def check_time(t: float) -> float:
    """Return the time `t` of a controller call as a float, if it is a finite number."""
    try:
        value = float(t)
    except (TypeError, ValueError):
        raise ValueError(f"`t` must be a number, got {t!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"`t` must be finite, got {t!r}")
    return value


def check_params(params, model: Model):
    """`params` for a linearization: None, a mapping by name, or a vector (np,)."""
    if params is None or isinstance(params, Mapping):
        if params:
            for k in params:
                check_name(k, model.param_names, "parameter")
            params = {k: float(as_vector(v, 1, f"params[{k!r}]")[0]) for k, v in params.items()}
        return params
    return as_vector(params, model.np, "params")
