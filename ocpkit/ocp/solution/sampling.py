"""Sampling a plan between its nodes on the transcription's own representation.

`Solution.x_at` and `Solution.u_at` call `sample_states` and `sample_controls`. Inside
interval ``k`` (``t_k <= t < t_{k+1}``; ``tf`` belongs to the last interval):

- collocation: the states follow the interval's Lagrange polynomial through ``x_k`` and the
  collocation states (read from the solved iterate by their labels), and collocated
  controls follow the polynomial through their values at the collocation roots;
- shooting: the controls are piecewise constant and the states follow the transcription's
  integrator, started at ``x_k`` and run over ``t - t_k`` with the same number of steps, so
  that ``t = t_{k+1}`` gives the integrator's own step (``x_{k+1}`` up to the continuity
  tolerance).

Each transcription says which, through its `Interpolant` (`Transcription.interpolant`).

A solution read back from a file without that information (a shooting plan, whose
integrator is not saved) falls back to straight lines between the nodes.

Shape rule, time-major as ``sol.x``: a scalar ``t`` gives ``(n,)``, an array ``(K,)`` gives
``(K, n)``. Times outside ``[0, tf]`` (beyond a round-off of ``1e-10 max(1, tf)``) and NaN
raise `DimensionError`, naming ``t`` and the horizon.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import DimensionError

__all__ = ["check_times", "sample_states", "sample_controls", "lagrange_basis", "state_polynomial",
           "attach_sampling"]

#: Times this far (relative to ``max(1, tf)``) outside the horizon are round-off, clipped.
HORIZON_SLACK = 1e-10


def lagrange_basis(roots: NDArray[np.float64], s: ArrayLike) -> NDArray[np.float64]:
    """Lagrange basis polynomials of `roots` at points `s`: shape (len(s), len(roots))."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    out = np.ones((s.size, roots.size))
    for j, rj in enumerate(roots):
        for m, rm in enumerate(roots):
            if m != j:
                out[:, j] *= (s - rm) / (rj - rm)
    return out


def check_times(t: ArrayLike, t_nodes: NDArray[np.float64]) -> tuple[np.ndarray, bool]:
    """Validate sample times against the horizon ``[t_nodes[0], t_nodes[-1]]``.

    Returns
    -------
    flat : ndarray, shape (K,)
        The times, round-off outside the horizon clipped.
    scalar : bool
        Whether `t` was a scalar.
    """
    try:
        tt = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(f"`t` must be a number or an array of numbers, got {t!r}") from None
    if tt.ndim > 1:
        raise DimensionError(f"`t` must be a scalar or 1-dimensional, got shape {tt.shape}")
    flat = tt.reshape(-1)
    t0, tf = float(t_nodes[0]), float(t_nodes[-1])
    if np.isnan(flat).any():
        raise DimensionError(f"`t` must not be NaN (the horizon is [{t0:g}, {tf:g}])")
    slack = HORIZON_SLACK * max(1.0, abs(tf))
    bad = (flat < t0 - slack) | (flat > tf + slack)
    if bad.any():
        first = float(flat[np.nonzero(bad)[0][0]])
        raise DimensionError(
            f"`t` must lie in the horizon [{t0:g}, {tf:g}], got {first:g}"
            + (f" ({int(bad.sum())} of {flat.size} outside)" if flat.size > 1 else ""))
    return np.clip(flat, t0, tf), tt.ndim == 0


def _interval_of(t_nodes: np.ndarray, flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval index and normalized time ``s in [0, 1]`` of each time."""
    N = t_nodes.size - 1
    k = np.clip(np.searchsorted(t_nodes, flat, side="right") - 1, 0, N - 1)
    h = t_nodes[k + 1] - t_nodes[k]
    s = np.where(h > 0, (flat - t_nodes[k]) / np.where(h > 0, h, 1.0), 0.0)
    return k, s


def _interpolant(nlp) -> Any:
    """The transcription's `Interpolant` of `nlp` (asked once per NLP)."""
    if nlp.sampling is None:
        nlp.sampling = nlp.transcription.interpolant(nlp)
    return nlp.sampling


def attach_sampling(sol: Any, nlp) -> None:
    """Give `sol` what `x_at` needs from `nlp` (called once per solve by `OCP`): the
    transcription's interpolant (`Transcription.interpolant`).

    A polynomial: its values at the interval's points (``sol.x_points``); a step function:
    the function that builds it (the interval map itself is built on the first `x_at`).
    """
    if sol._w is None:
        return
    interp = _interpolant(nlp)
    if interp.columns is not None:
        values = np.concatenate([sol.x[:-1, None, :], sol._w[interp.columns]], axis=1)
        sol.x_points = (interp.roots, values)
        return
    if interp.step is not None and sol._problem is not None:
        sol._sampler = interp.step


def state_polynomial(sol: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The collocation polynomials of `sol`'s states.

    Returns
    -------
    (roots, values) or None
        ``roots`` (d+1,): 0 and the collocation roots in [0, 1]; ``values`` (N, d+1, nx):
        the node state and the collocation states of each interval. None when `sol` is not
        a collocation solution.
    """
    return sol.x_points


def _shooting_interval(sol: Any) -> ca.Function | None:
    """``Phi(x, u, h, t0, p, v) -> (x_next, q)`` of `sol`'s transcription's step function
    (built once per solution, on the first call), or None.
    """
    if isinstance(sol._sampler, ca.Function):
        return sol._sampler
    if sol._sampler is None or sol._problem is None:
        return None
    phi = sol._sampler(sol._problem[0])  # None: no step function (a DAE), lines between nodes
    sol._sampler = phi
    return phi


def sample_states(sol: Any, t: ArrayLike) -> NDArray[np.float64]:
    """`Solution.x_at`: states at `t`, shape (nx,) or (K, nx)."""
    flat, scalar = check_times(t, sol.t)
    if flat.size == 0:  # no times: no rows (CasADi maps no zero-length batch)
        return np.zeros((0, sol.x.shape[1]))
    k, s = _interval_of(sol.t, flat)
    poly = state_polynomial(sol)
    if poly is not None:
        roots, values = poly
        out = np.einsum("kd,kdn->kn", lagrange_basis(roots, s), values[k])
    else:
        phi = _shooting_interval(sol)
        if phi is not None:
            h = flat - sol.t[k]
            from .resimulate import _model_parameters

            pv = np.asarray(sol._problem[1], dtype=float).reshape(-1, 1)
            vv = _model_parameters(sol)[1].reshape(-1, 1)
            K = flat.size
            if sol.u_points is None:
                res = phi.map(K)(sol.x[k].T, sol.u[k].T, h.reshape(1, -1),
                                 sol.t[k].reshape(1, -1), np.tile(pv, (1, K)),
                                 np.tile(vv, (1, K)))
            else:  # the whole interval's control, its first fraction s integrated
                H = sol.t[k + 1] - sol.t[k]
                Uk = sol.u_points[1][k].reshape(K, -1)  # (K, d * nu): vec of (nu, d)
                res = phi.map(K)(sol.x[k].T, Uk.T, H.reshape(1, -1), sol.t[k].reshape(1, -1),
                                 np.tile(pv, (1, K)), np.tile(vv, (1, K)), s.reshape(1, -1))
            out = np.asarray(res[0], dtype=float).T.reshape(K, sol.x.shape[1])
            at_node = s == 0.0  # exactly the node: its value, not a zero-length step
            out[at_node] = sol.x[k[at_node]]
        else:
            out = np.stack([np.interp(flat, sol.t, sol.x[:, i]) for i in range(sol.x.shape[1])],
                           axis=1)
    return out[0] if scalar else out


def sample_controls(sol: Any, t: ArrayLike) -> NDArray[np.float64]:
    """`Solution.u_at`: controls at `t`, shape (nu,) or (K, nu)."""
    flat, scalar = check_times(t, sol.t)
    k, s = _interval_of(sol.t, flat)
    if sol.u_points is None:
        out = sol.u[k]
    else:
        roots, vals = sol.u_points
        out = np.einsum("kd,kdn->kn", lagrange_basis(roots, s), vals[k])
    return out[0] if scalar else out
