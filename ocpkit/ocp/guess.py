"""Initial guesses: the default straight line, user dicts and previous solutions.

A guess is resolved into three things over the horizon fraction ``tau in [0, 1]``:
``X(tau) -> (k, nx)``, ``U(tau) -> (k, nu)`` and a final time, so that any transcription
can place it on its own variables (nodes, collocation points) by their ``tau``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._validation import as_vector
from ..errors import DimensionError, OptionError
from .solution import Solution

__all__ = ["Guess", "resolve_guess", "GUESS_KEYS"]

GUESS_KEYS = ("x", "u", "tf")
TrajFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass
class Guess:
    X: TrajFn  # tau (k,) -> (k, nx)
    U: TrajFn  # tau (k,) -> (k, nu)
    tf: float
    source: Solution | None = None


def _interp_rows(tau_nodes: np.ndarray, values: np.ndarray) -> TrajFn:
    def f(tau):
        return np.stack([np.interp(tau, tau_nodes, values[:, i]) for i in range(values.shape[1])], axis=1)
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
    arr = np.asarray(value, dtype=float)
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


def resolve_guess(guess, default: Guess, node_tau: np.ndarray, nx: int, nu: int) -> Guess:
    """Combine a user guess with the default one.

    Parameters
    ----------
    guess : None, Solution or dict
        A dict may have any of ``"x"``, ``"u"``, ``"tf"``; keys left out use the default.
    default : Guess
    node_tau : ndarray, shape (N+1,)
        The transcription's node positions.
    """
    if guess is None:
        return default
    if isinstance(guess, Solution):
        tf = float(guess.tf)
        tau_s = guess.t / tf if tf > 0 else np.linspace(0, 1, guess.x.shape[0])
        return Guess(_interp_rows(tau_s, guess.x), _hold_rows(tau_s[:-1], guess.u), tf, guess)
    if not isinstance(guess, Mapping):
        raise TypeError(f"`guess` must be a Solution or a dict with keys {GUESS_KEYS}, got {type(guess).__name__}")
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
    return Guess(X, U, tf)
