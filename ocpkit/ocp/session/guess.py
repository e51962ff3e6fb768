"""Initial guesses: the default straight line, user dicts and previous solutions.

A guess is resolved into three things over the horizon fraction ``tau in [0, 1]``:
``X(tau) -> (k, nx)``, ``U(tau) -> (k, nu)`` and a final time, so that any transcription
can place it on its own variables (nodes, collocation points) by their ``tau``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..._validation import as_vector
from ...errors import DimensionError, OptionError
from ..solution.solution import Solution

__all__ = ["Guess", "resolve_guess", "repair_guess", "straight_line_guess", "GUESS_KEYS"]

GUESS_KEYS = ("x", "u", "tf", "variables")
TrajFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass
class Guess:
    """A guess as functions of the horizon fraction tau, with tf and design variables."""

    X: TrajFn  # tau (k,) -> (k, nx)
    U: TrajFn  # tau (k,) -> (k, nu)
    tf: float
    source: Solution | None = None
    variables: Mapping | None = None  # design variable guesses by name


def _interp_rows(tau_nodes: np.ndarray, values: np.ndarray) -> TrajFn:
    def f(tau):
        return np.stack(
            [np.interp(tau, tau_nodes, values[:, i]) for i in range(values.shape[1])], axis=1)
    return f


def _hold_rows(tau_nodes: np.ndarray, values: np.ndarray) -> TrajFn:
    def f(tau):
        k = np.clip(np.searchsorted(tau_nodes, tau + 1e-12, side="right") - 1, 0, len(values) - 1)
        return values[k]
    return f


def _from_entry(value, n: int, name: str, tf: float, node_tau: np.ndarray, hold: bool) -> TrajFn:
    """One dict entry: an array over the nodes, a constant vector, or a function of time."""
    if callable(value):
        def f(tau, value=value):
            try:
                rows = np.array([value(float(s) * tf) for s in np.atleast_1d(tau)], dtype=float)
            except (TypeError, ValueError) as exc:
                raise DimensionError(f"`guess[{name!r}](t)` must return a numeric vector "
                                     f"of length {n}: {exc}") from None
            if rows.ndim == 1 and n == 1:
                rows = rows[:, None]
            if rows.ndim != 2 or rows.shape[1] != n or not np.all(np.isfinite(rows)):
                raise DimensionError(f"`guess[{name!r}](t)` must return a finite vector of "
                                     f"length {n}, got shape {rows.shape[1:]}")
            return rows
        f(np.array([0.0]))  # fail early, naming the entry
        return f
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(f"`guess[{name!r}]` must be numeric, an array or a function of t, "
                             f"got {value!r}") from None
    if arr.ndim <= 1:
        vec = as_vector(arr, n, f"guess[{name!r}]")
        return lambda tau: np.tile(vec, (np.size(tau), 1))
    nodes = node_tau if not hold else node_tau[:-1]
    if arr.shape != (nodes.size, n):
        raise DimensionError(
            f"`guess[{name!r}]` must have shape ({nodes.size}, {n}) (one row per "
            f"{'interval' if hold else 'node'}), a vector of length {n}, or a function of t; "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"`guess[{name!r}]` must be finite")
    return _hold_rows(nodes, arr) if hold else _interp_rows(nodes, arr)


def _inside(value: float, lo: float, hi: float, prefer_mid: bool = False) -> float:
    if prefer_mid and np.isfinite(lo) and np.isfinite(hi):
        return 0.5 * (lo + hi)
    return float(np.clip(value, lo, hi))


def straight_line_guess(initial: Mapping[int, float], final: Mapping[int, float], x_bounds: tuple,
                        u_bounds: tuple, tf: float) -> Guess:
    """States on the line between the fixed boundary states, controls constant.

    A state fixed at one end only stays at that value; a free one at 0 moved into its
    bounds. Controls sit at the middle of finite bounds, else at 0 moved into them.
    """
    (x_lb, x_ub), (u_lb, u_ub) = x_bounds, u_bounds
    nx = len(x_lb)
    x0, x1 = np.zeros(nx), np.zeros(nx)
    for i in range(nx):
        a, b = initial.get(i), final.get(i)
        mid = _inside(0.0, x_lb[i], x_ub[i])
        x0[i] = a if a is not None else (b if b is not None else mid)
        x1[i] = b if b is not None else x0[i]
    u_const = np.array([_inside(0.0, lo, hi, prefer_mid=True) for lo, hi in zip(u_lb, u_ub)])
    X = lambda tau: x0[None, :] + np.asarray(tau)[:, None] * (x1 - x0)[None, :]  # noqa: E731
    U = lambda tau: np.tile(u_const, (np.size(tau), 1))  # noqa: E731
    return Guess(X, U, float(tf))


def _states_on_own_polynomial(sol: Solution, t0: float, tau: np.ndarray) -> np.ndarray:
    return sol.x_at(t0 + np.clip(tau, 0.0, 1.0) * sol.tf)


def _controls_on_own_polynomial(sol: Solution, t0: float, tau: np.ndarray) -> np.ndarray:
    return sol.u_at(t0 + np.clip(tau, 0.0, 1.0) * sol.tf)


def resolve_guess(guess, default: Guess, node_tau: np.ndarray, nx: int, nu: int) -> Guess:
    """Combine a user guess with the default one.

    Parameters
    ----------
    guess : None, Solution or dict
        A dict may have any of ``"x"``, ``"u"``, ``"tf"``, ``"variables"`` (design
        variable values by name); keys left out use the default.
    default : Guess
        The default guess, for what the user's leaves out.
    node_tau : ndarray, shape (N+1,)
        The transcription's node positions.
    nx, nu : int
        Numbers of states and controls, against which a `Solution` guess is checked.
    """
    if guess is None:
        return default
    if isinstance(guess, Solution):
        if guess.x.shape[1:] != (nx,) or guess.u.shape[1:] != (nu,):
            raise DimensionError(
                f"`guess` is a Solution of a model with {guess.x.shape[1]} states and "
                f"{guess.u.shape[1]} controls ({', '.join(guess.state_names)}); this OCP's "
                f"model has {nx} and {nu}"
            )
        tf = float(guess.tf)
        # A phase of a trajectory lives on [t0, t0 + tf] (physical time): positions in
        # the horizon are measured from its start
        t0 = float(guess.t[0])
        tau_s = (guess.t - t0) / tf if tf > 0 else np.linspace(0, 1, guess.x.shape[0])
        X, U = _interp_rows(tau_s, guess.x), _hold_rows(tau_s[:-1], guess.u)
        if guess.x_points is not None:  # collocation: its own polynomials (mesh refinement)
            X = partial(_states_on_own_polynomial, guess, t0)
        if guess.u_points is not None:
            U = partial(_controls_on_own_polynomial, guess, t0)
        return Guess(X, U, tf, guess)
    if not isinstance(guess, Mapping):
        raise TypeError(f"`guess` must be a Solution or a dict with keys {GUESS_KEYS}, "
                        f"got {type(guess).__name__}")
    unknown = [k for k in guess if k not in GUESS_KEYS]
    if unknown:
        raise OptionError(f"unknown `guess` key(s) {unknown}; valid: {', '.join(GUESS_KEYS)}")
    tf = default.tf
    if "tf" in guess:
        tf = float(as_vector(guess["tf"], 1, "guess['tf']")[0])
        if tf <= 0:
            raise ValueError(f"`guess['tf']` must be > 0, got {tf}")
    X = _from_entry(guess["x"], nx, "x", tf, node_tau, False) if "x" in guess else default.X
    U = _from_entry(guess["u"], nu, "u", tf, node_tau, True) if "u" in guess else default.U
    variables = guess.get("variables")
    if variables is not None and not isinstance(variables, Mapping):
        raise TypeError(f"`guess['variables']` must be a dict of name to value, got "
                        f"{type(variables).__name__}")
    return Guess(X, U, tf, variables=variables)


def repair_guess(guess: Guess, g: ca.SX, symbols: tuple, pv: np.ndarray, lb: np.ndarray,
                 ub: np.ndarray, node_tau: np.ndarray, *, with_tau: bool = False) -> Guess:
    """Project guess nodes that violate a path constraint onto its boundary.

    Each interior node that violates a path constraint takes minimum-norm Gauss-Newton
    steps ``x += (J P)^+ (bound - g)`` on its violated rows, ``P`` the projection
    perpendicular to the path (each step at most 2 % of the guess's extent long). Where
    a violated row has no gradient across the path (a line through a circular
    obstacle's centre) the node is first moved perpendicular to the line, along the
    first state axis the row depends on (for a path in the (x, y) plane: to the right of
    the direction of travel). The guess then passes the obstacle on one side, as a
    smooth detour, by construction and not by round-off.

    Parameters
    ----------
    guess : Guess
        The guess to repair.
    g : casadi.SX
        The path constraints ``lb <= g(x, u, p) <= ub``.
    symbols : (x, u, p)
        The SX symbols `g` is built of.
    pv : ndarray
        Parameter values.
    lb, ub : ndarray
        Bounds of `g`.
    node_tau : ndarray, shape (N+1,)
        The nodes' positions in [0, 1].
    with_tau : bool, optional
        The last entry of ``p`` is the node's position in [0, 1] (for constraints that
        read the time): each node is checked with its own.
    """
    xs = guess.X(node_tau)
    us = guess.U(node_tau)
    x, u, p = symbols
    jac = ca.Function("Gx", [x, u, p], [g, ca.jacobian(g, x)])
    support = np.array(ca.DM(ca.jacobian(g, x).sparsity(), 1)) != 0
    span = np.maximum(np.abs(xs).max(axis=0), 1.0)
    new = xs.copy()
    nx = xs.shape[1]
    for k in _violating(jac, xs, us, pv, lb, ub, node_tau, with_tau):
        uk = us[min(k, len(us) - 1)]
        xk = xs[k].copy()
        cap = 0.02 * float(span.max())
        tangent = xs[k + 1] - xs[k - 1]
        tn = np.linalg.norm(tangent)
        # Steps perpendicular to the path keep the nodes' spacing along it.
        P = np.eye(nx) - np.outer(tangent, tangent) / tn**2 if tn > 0 else np.eye(nx)
        pk = np.append(pv, node_tau[k]) if with_tau else pv
        for _ in range(100):
            gv, J = jac(xk, uk, pk)
            gv, J = np.asarray(gv).ravel(), np.asarray(J)
            target = np.clip(gv, lb, ub)
            bad = np.abs(target - gv) > 1e-9
            if not bad.any():
                break
            Jp = J @ P
            flat = bad & (np.linalg.norm(Jp, axis=1) <= 1e-9 * (1.0 + np.linalg.norm(J, axis=1)))
            if flat.any():
                for i in np.nonzero(flat)[0]:
                    sup = np.nonzero(support[i])[0]
                    t_sup = np.zeros(nx)
                    t_sup[sup] = tangent[sup]
                    xk = xk + 1e-3 * span * _normal(t_sup, sup)
                continue
            # Overshoot by 1 % so the node ends strictly inside the feasible side.
            step = P @ np.linalg.lstsq(Jp[bad], 1.01 * (target - gv)[bad], rcond=None)[0]
            norm = np.linalg.norm(step)
            xk = xk + (step if norm <= cap else step * (cap / norm))
        new[k] = xk
    shift = new - xs
    if not np.any(shift):
        return guess
    X0 = guess.X
    return Guess(lambda tau: X0(tau) + np.stack(
        [np.interp(tau, node_tau, shift[:, i]) for i in range(xs.shape[1])], axis=1),
        guess.U, guess.tf, guess.source)


def _violating(jac: ca.Function, xs: np.ndarray, us: np.ndarray, pv: np.ndarray,
               lb: np.ndarray, ub: np.ndarray, node_tau: np.ndarray,
               with_tau: bool) -> list[int]:
    """The interior nodes whose guess violates a path constraint, found by one call of
    `jac` mapped over them (the same values as node by node): the others stay as they are.
    """
    ks = np.arange(1, len(node_tau) - 1)
    if not ks.size:
        return []
    uk = us[np.minimum(ks, len(us) - 1)]
    pk = np.repeat(np.asarray(pv, dtype=float).reshape(-1, 1), ks.size, axis=1)
    if with_tau:
        pk = np.vstack([pk, np.asarray(node_tau, dtype=float)[ks].reshape(1, -1)])
    gv = np.asarray(jac.map(int(ks.size))(xs[ks].T, uk.T, pk)[0]).T  # (K, ng)
    target = np.clip(gv, lb, ub)
    return [int(k) for k in ks[(np.abs(target - gv) > 1e-9).any(axis=1)]]


def _normal(tangent: np.ndarray, support: np.ndarray) -> np.ndarray:
    """A unit vector on `support`, orthogonal to `tangent`: the first such basis direction."""
    n = np.linalg.norm(tangent)
    t = tangent / n if n > 0 else tangent
    for j in support:
        e = np.zeros_like(tangent)
        e[j] = 1.0
        v = e - (e @ t) * t
        if np.linalg.norm(v) > 1e-6:
            return v / np.linalg.norm(v)
    return np.zeros_like(tangent)
