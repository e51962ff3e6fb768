"""The starts of a multi-start search: the guess itself, routings around path constraints,
and random perturbations, all reproducible from one seed.

Every start but the first is a dict guess with arrays over the transcription's nodes
(``"x"`` of shape (N+1, nx), ``"u"`` of shape (N, nu)) and a ``"tf"``, so it pickles with
the standard library and is placed on the NLP exactly as `OCP.solve` places a user's dict.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..session.guess import resolve_guess

__all__ = ["DEFAULT_SPREAD", "Start", "make_starts"]

#: Default perturbation size, a fraction of each state's and control's range.
DEFAULT_SPREAD = 0.25
_MODES = 3  # sine modes of a state perturbation (zero at both ends of the horizon)
_VIOLATION_TOL = 1e-9


@dataclass(frozen=True)
class Start:
    """One start of the search.

    Attributes
    ----------
    index : int
        Its place in the search (0 is the unperturbed guess).
    label : str
        How it was made: ``"guess"``, ``"route c1 +"`` (path constraint row 1 passed on the
        + side of the straight line), ``"random/<base>"``.
    guess : dict or None
        What `OCP.solve` receives as ``guess`` (None: the default guess, for start 0).
    """

    index: int
    label: str
    guess: Any


@dataclass(frozen=True)
class _Base:
    label: str
    x: NDArray[np.float64]  # (N+1, nx) over the nodes
    u: NDArray[np.float64]  # (N, nu) over the intervals
    tf: float

    def as_guess(self) -> dict[str, Any]:
        return {"x": self.x.copy(), "u": self.u.copy(), "tf": float(self.tf)}


def _ranges(values: NDArray[np.float64], lb: NDArray[np.float64],
            ub: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each column's range: its finite bounds, else the guess's extent (at least 1)."""
    extent = np.maximum(values.max(axis=0) - values.min(axis=0),
                        1.0) if values.size else np.ones(len(lb))
    finite = np.isfinite(lb) & np.isfinite(ub)
    span = np.where(finite, ub, 0.0) - np.where(finite, lb, 0.0)
    return np.where(finite & (span > 0), span, extent)


def _path_values(ocp: Any, spec: Any, x: np.ndarray, u: np.ndarray, tf: float,
                 tau: np.ndarray) -> np.ndarray:
    """The path constraint rows at every node, shape (N+1, ng)."""
    st = ocp.statement
    pv, v0 = st.parameter_values, st.variable_guess
    nodes = len(tau)
    uk = u[np.minimum(np.arange(nodes), len(u) - 1)] if len(u) else np.zeros((nodes, 0))
    # one call of the row function mapped over the nodes (the parameters are shared)
    g = spec.path.map(nodes)(x.T, uk.T, (tau * tf)[None, :], pv, v0)
    return np.asarray(g).T.reshape(nodes, -1)


def _violated(g: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    return (g < lb - _VIOLATION_TOL) | (g > ub + _VIOLATION_TOL)


def _routes(ocp: Any, spec: Any, line: _Base, tau: np.ndarray) -> list[_Base]:
    """Two detours (one each side) of `line` around every path constraint row it violates.

    The detour moves the nodes perpendicular to the line, in the plane of the first two
    states the row depends on, by a smooth bump ``h sin(pi tau^a)`` peaking where the line
    violates the row; ``h`` is the smallest of a ladder of heights that clears the row at
    every node, times 1.25.
    """
    if spec.path is None:
        return []
    lb, ub = spec.path_lb, spec.path_ub
    g = _path_values(ocp, spec, line.x, line.u, line.tf, tau)
    depends = np.array(ca.DM(spec.path.sparsity_jac(0, 0), 1)) != 0  # (ng, nx)
    routes: list[_Base] = []
    for j in range(g.shape[1]):
        bad = _violated(g[:, j], lb[j], ub[j])
        states = np.nonzero(depends[j])[0][:2]
        if not bad.any() or states.size == 0:
            continue
        centre = float(np.clip(tau[bad].mean(), 0.1, 0.9))
        bump = np.sin(np.pi * tau ** (np.log(0.5) / np.log(centre)))
        delta = line.x[-1, states] - line.x[0, states]
        length = float(np.linalg.norm(delta))
        if states.size == 2:
            normal = np.array([-delta[1], delta[0]]) / length if length > 0 else np.array([1.0,
                                                                                           0.0])
        else:
            normal = np.array([1.0])
        scale = max(length, float(np.max(np.abs(line.x[:, states]))), 1.0)
        for side, sign in (("+", 1.0), ("-", -1.0)):
            for h in scale * np.linspace(0.05, 2.0, 40):
                x = line.x.copy()
                x[:, states] += sign * h * bump[:, None] * normal[None, :]
                gj = _path_values(ocp, spec, x, line.u, line.tf, tau)[:, j]
                if not _violated(gj, lb[j], ub[j]).any():
                    x = line.x.copy()
                    x[:, states] += sign * 1.25 * h * bump[:, None] * normal[None, :]
                    routes.append(_Base(f"route c{j} {side}", x, line.u.copy(), line.tf))
                    break
    return routes


_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def _tf_draws(ocp: Any, tf0: float, m: int, spread: float, rng: np.random.Generator) -> np.ndarray:
    """`m` horizon guesses spread over the free horizon's range in log scale: a golden-ratio
    sequence from a random offset, so that the first k of any m are the same k.
    """
    horizon = ocp.horizon
    offset = rng.random()  # drawn always: the other draws do not depend on the horizon
    if not horizon.free or m == 0:
        return np.full(m, tf0)
    factor = 1.0 + 4.0 * spread
    lo, hi = float(horizon.lower), float(horizon.upper)
    if not (np.isfinite(lo) and lo > 0 and np.isfinite(hi)):
        lo, hi = max(lo, tf0 / factor), min(hi, tf0 * factor)
    lo = max(lo, 1e-6 * tf0)
    if not hi > lo:
        return np.full(m, tf0)
    cells = (offset + _GOLDEN * np.arange(m)) % 1.0
    return np.exp(np.log(lo) + cells * (np.log(hi) - np.log(lo)))


def _state_modes(tau: np.ndarray, fixed_start: bool, fixed_end: bool) -> np.ndarray:
    """(N+1, _MODES) shapes that vanish at a fixed end only: sines, quarter-waves, cosines."""
    k = np.arange(1, _MODES + 1)
    if fixed_start and fixed_end:
        return np.sin(np.pi * np.outer(tau, k))
    if fixed_start:
        return np.sin(np.pi * np.outer(tau, k - 0.5))
    if fixed_end:
        return np.cos(np.pi * np.outer(tau, k - 0.5))
    return np.cos(np.pi * np.outer(tau, k - 1))


def _perturbed(ocp: Any, base: _Base, tau: np.ndarray, tf: float, spread: float,
               x_range: np.ndarray, u_range: np.ndarray, rng: np.random.Generator) -> dict[str,
                                                                                           Any]:
    nx, nu = base.x.shape[1], base.u.shape[1]
    modes = np.arange(1, _MODES + 1)
    a = rng.standard_normal((_MODES, nx)) / modes[:, None]
    st = ocp.statement
    x = base.x.copy()
    for i in range(nx):
        fixed = _state_modes(tau, i in st.initial, i in st.final)
        x[:, i] += spread * x_range[i] * (fixed @ a[:, i])
    x = np.clip(x, *st.state_bounds)
    tau_u = tau[:-1]
    b = rng.standard_normal((_MODES + 1, nu)) / np.concatenate([[1.0], modes])[:, None]
    shapes = np.cos(np.pi * np.outer(tau_u, np.arange(_MODES + 1)))
    u = np.clip(base.u + spread * u_range[None, :] * (shapes @ b), *st.control_bounds)
    return {"x": x, "u": u, "tf": float(tf)}


def make_starts(ocp: Any, nlp: Any, n: int, seed: int | np.random.Generator, spread: float,
                guess: Any = None) -> list[Start]:
    """The `n` starts of a search, reproducible from `seed`.

    Start 0 is `guess` itself (None: the default guess, exactly as `OCP.solve` uses it).
    Then, for every path constraint row the straight line (or the guess's path) violates,
    one routing on each side of it (`_routes`). The rest are random: the guess or one of
    the routings in turn, each state moved by ``spread * range * sum_k a_k phi_k(tau) / k``
    (k = 1..3, ``a_k ~ N(0, 1)``; ``phi_k`` sines that vanish where the state is fixed:
    ``sin(k pi tau)`` with both ends fixed, ``sin((k - 1/2) pi tau)`` with the start only,
    ``cos((k - 1/2) pi tau)`` with the end only, ``cos((k - 1) pi tau)`` with neither), each
    control by a cosine series of the same size clipped to its bounds, and a free horizon's
    guess spread in log scale over its bounds (finite, positive ones; else over
    ``[tf / (1 + 4 spread), tf (1 + 4 spread)]``) by a golden-ratio sequence. The first k
    starts of a search of n > k are those of a search of k: more starts never find less.
    A range is a state's or control's finite bounds, else the guess's extent (at least 1).

    Parameters
    ----------
    ocp : OCP
        The problem: its model's sizes, bounds, fixed boundary states and default guess.
    nlp : NLP
        The built NLP (its nodes and path constraints).
    n : int
        Number of starts (>= 1).
    seed : int or numpy.random.Generator
        The random perturbations' seed, or the generator to draw them from; the same seed
        gives the same starts.
    spread : float
        Size of the random perturbations, a fraction of each state's and control's range.
    guess : Solution or dict, optional
        The guess the starts perturb, as `OCP.solve` takes it (None: the default guess).

    Returns
    -------
    list of Start, length n
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    tau = np.asarray(nlp.node_tau, dtype=float)
    nx, nu = ocp.model.nx, ocp.model.nu
    default = ocp.default_guess()
    resolved = resolve_guess(guess, default, tau, nx, nu)  # checks the guess's shapes
    line = _Base("guess", resolved.X(tau), resolved.U(tau[:-1]), float(resolved.tf))
    if guess is None:
        fixed = ocp.statement.repair_guess(resolved, nlp.spec, tau)
        base = _Base("guess", fixed.X(tau), fixed.U(tau[:-1]), float(fixed.tf))
    else:
        base = line
    starts = [Start(0, "guess", guess)]
    routes = _routes(ocp, nlp.spec, line, tau)
    starts += [Start(len(starts) + i, r.label, r.as_guess()) for i, r in enumerate(routes[: n - 1])]
    bases = [base, *routes]
    m = n - len(starts)
    tfs = _tf_draws(ocp, base.tf, m, spread, rng)
    x_range = _ranges(base.x, *ocp.statement.state_bounds)
    u_range = _ranges(base.u, *ocp.statement.control_bounds)
    for k in range(m):
        b = bases[k % len(bases)]
        g = _perturbed(ocp, b, tau, tfs[k], spread, x_range, u_range, rng)
        starts.append(Start(len(starts), f"random/{b.label}", g))
    return starts


def make_trajectory_starts(traj: Any, transcriptions: list, n: int,
                           seed: int | np.random.Generator, spread: float,
                           guess: Any = None) -> list[Start]:
    """The `n` starts of a `Trajectory`: each phase's starts (`make_starts`, from the
    trajectory's linked default guess of that phase, or the phase's part of `guess`) taken
    side by side, start 0 being `guess` itself.

    Each phase draws from its own stream, spawned from `seed`.
    """
    from ..phases.trajectory import _phase_guesses

    given = _phase_guesses(traj, guess)  # checks the guess's length; links the defaults
    if isinstance(seed, np.random.Generator):
        streams = seed.spawn(len(traj.phases))
    else:
        streams = [
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(len(traj.phases))]
    per_phase = [make_starts(o, o.build(tr), n, rng, spread, g)
                 for o, tr, rng, g in zip(traj.phases, transcriptions, streams, given)]
    starts = [Start(0, "guess", guess)]
    for i in range(1, n):
        labels = [p[i].label for p in per_phase]
        label = labels[0] if len(set(labels)) == 1 else " | ".join(labels)
        starts.append(Start(i, label, [p[i].guess for p in per_phase]))
    return starts
