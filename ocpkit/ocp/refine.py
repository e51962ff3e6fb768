"""Mesh refinement to a tolerance: `Refinement` and the loop behind ``OCP.solve(..., refine=)``.

Each round solves on the current mesh, then estimates every interval's relative state
error between its nodes: the plan's own states (`Solution.x_at`: the collocation
polynomial, or the shooting integrator) against an accurate integration (CVODES,
tolerances 1e-10) of the plan's controls started at the interval's first node, at
`Refinement.points` points inside the interval, each state scaled by ``1 + max |x_i|`` over
the nodes (the GPOPS-II scaling). Shooting plans also carry the error of their
piecewise-constant controls: the same integration with the controls interpolated linearly
between neighbouring intervals (what a smooth optimal control looks like) against the
constant one. Intervals whose error exceeds the tolerance are split into equal parts, as
many as the method's order says are needed (at least 2, at most `Refinement.max_split`),
or (``strategy="degree"``) the collocation degree rises first;
the next round starts from the previous solution, primal and dual (multipliers matched by
label, `ocpkit.ocp.nlp.duals`), with the warm-start solver settings.

Shooting (``Refinement.shooting="order"``, the default) keeps the two parts of its error
apart (`shooting_errors`): the integration error raises the integrator's order (Euler to
RK4, then RK4 substeps), which adds no variables, and only the intervals whose controls'
error exceeds ``control_tol`` (default ``sqrt(tol)``) are split (`refine_shooting`). A
refinement that runs past `PROGRESS_AFTER` seconds prints its rounds to stderr;
``max_time`` bounds its wall time.

The result is the last round's `Solution`, with ``stats.mesh_history`` (one dict per
round; ``stats.build_time`` and ``stats.solve_time`` are the last round's, the totals are
sums over the history). Not meeting the tolerance within `max_rounds` or `max_intervals` is
``success=False`` with status ``"mesh_tolerance_not_met"``, not an exception.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._validation import check_int
from ..errors import OCPDefinitionError

if TYPE_CHECKING:
    from .solution.solution import Solution
    from .transcriptions.base import Transcription

__all__ = ["Refinement", "as_refinement", "interval_errors", "refine_mesh", "solve_refined",
           "NOT_MET", "STRATEGIES", "SHOOTING_STRATEGIES", "shooting_errors", "refine_shooting"]

#: The status of a refined solution whose tolerance was not met within the limits.
NOT_MET = "mesh_tolerance_not_met"
#: How a round refines: split intervals, or raise the collocation degree first.
STRATEGIES = ("split", "degree")
#: How a round refines a shooting transcription (`Refinement.shooting`).
SHOOTING_STRATEGIES = ("order", "split")
#: Seconds after which a refinement prints its rounds (``Refinement(progress=None)``).
PROGRESS_AFTER = 5.0
#: The most RK4 substeps ``shooting="order"`` raises an interval's integrator to.
MAX_SUBSTEPS = 16


@dataclass(frozen=True)
class Refinement:
    """How to refine a mesh.

    Parameters
    ----------
    tol : float
        Tolerance on the relative state error between nodes, > 0 (``1e-6``, say).
    max_rounds : int, optional
        Solves at most, the first included (default 10).
    max_intervals : int, optional
        The largest mesh allowed (default 5000); a round that would need more stops.
    max_split : int, optional
        The most parts one interval is split into in one round (default 4).
    points : int, optional
        Check points per interval for the error estimate (default 8).
    strategy : {"split", "degree"}, optional
        "split" (default): split the intervals over the tolerance. "degree": first raise
        the collocation degree, one per round, up to `max_degree` (for the whole mesh:
        `DirectCollocation` has one degree), then split. Shooting always splits.
    max_degree : int, optional
        The highest degree "degree" raises to (default 6, at most 9).
    shooting : {"order", "split"}, optional
        How a shooting transcription refines. "order" (default): the integration error
        (the plan's states against an accurate integration of its own controls) raises the
        integrator's order first (Euler to RK4, then more RK4 substeps: no new
        variables), and only the intervals whose controls' error exceeds `control_tol` are
        split. "split": split every interval whose larger error exceeds `tol`.
    control_tol : float, optional
        Tolerance on the piecewise-constant controls' error (their linear interpolation
        against the constant one, relative as the states) with ``shooting="order"``;
        default ``sqrt(tol)``. `tol` bounds the plan's accuracy (its states against its own
        controls, what `Solution.verdict` checks); `control_tol` bounds how far the
        piecewise-constant plan is from the continuous optimum (the cost's relative error
        is of its size: 1.0e-3 at 1e-3 on ``x' = u``). ``control_tol=tol`` asks for the
        continuous optimum at `tol`, which constant controls reach only on a very fine
        mesh (they converge with h^2; collocation's polynomial controls much faster).
    max_time : float, optional
        Wall-time budget of the whole refinement [s]: a round that ends past it stops with
        ``mesh_tolerance_not_met`` and a message (default None: no budget).
    progress : bool or None, optional
        Print one line per round (round, N, error, time) to stderr: True always, False
        never, None (default) once the refinement has run for `PROGRESS_AFTER` seconds.
    """

    tol: float
    max_rounds: int = 10
    max_intervals: int = 5000
    max_split: int = 4
    points: int = 8
    strategy: str = "split"
    max_degree: int = 6
    shooting: str = "order"
    control_tol: float | None = None
    max_time: float | None = None
    progress: bool | None = None

    def __post_init__(self) -> None:
        if isinstance(self.tol, (bool, np.bool_, str, bytes)):
            raise OCPDefinitionError(f"`tol` must be a number, got {self.tol!r}")
        try:
            tol = float(self.tol)
        except (TypeError, ValueError):
            raise OCPDefinitionError(f"`tol` must be a number, got {self.tol!r}") from None
        if not math.isfinite(tol) or tol <= 0:
            raise OCPDefinitionError(f"`tol` must be finite and > 0, got {self.tol!r}")
        object.__setattr__(self, "tol", tol)
        object.__setattr__(self, "max_rounds", check_int(self.max_rounds, "max_rounds", 1))
        object.__setattr__(self, "max_intervals", check_int(self.max_intervals, "max_intervals", 1))
        object.__setattr__(self, "max_split", check_int(self.max_split, "max_split", 2))
        object.__setattr__(self, "points", check_int(self.points, "points", 1))
        if self.strategy not in STRATEGIES:
            raise OCPDefinitionError(
                f"`strategy` must be one of {', '.join(map(repr, STRATEGIES))}, got {self.strategy!r}")
        max_degree = check_int(self.max_degree, "max_degree", 1)
        if max_degree > 9:
            raise OCPDefinitionError(f"`max_degree` must be <= 9, got {max_degree}")
        object.__setattr__(self, "max_degree", max_degree)
        if self.shooting not in SHOOTING_STRATEGIES:
            raise OCPDefinitionError(
                f"`shooting` must be one of {', '.join(map(repr, SHOOTING_STRATEGIES))}, "
                f"got {self.shooting!r}")
        for name in ("control_tol", "max_time"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _positive(value, name))
        if self.progress is not None and not isinstance(self.progress, (bool, np.bool_)):
            raise OCPDefinitionError(f"`progress` must be True, False or None, got "
                                     f"{self.progress!r}")


def _positive(value: Any, name: str) -> float:
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise OCPDefinitionError(f"`{name}` must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OCPDefinitionError(f"`{name}` must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise OCPDefinitionError(f"`{name}` must be finite and > 0, got {value!r}")
    return v


def as_refinement(refine: float | Refinement) -> Refinement:
    """The `refine` argument of `OCP.solve` as a `Refinement` (a float is its tolerance)."""
    if isinstance(refine, Refinement):
        return refine
    if isinstance(refine, bool) or not isinstance(refine, (int, float)):
        raise OCPDefinitionError(
            f"`refine` must be a tolerance (a float such as 1e-6) or a Refinement, got {refine!r}")
    return Refinement(float(refine))


def _order(transcription: "Transcription") -> int:
    """The power of the step length the estimated error shrinks with inside an interval."""
    degree = getattr(transcription, "degree", None)
    if degree is not None:
        return int(degree) + 1
    return 2  # shooting: piecewise-constant controls, state error O(h^2) inside an interval


def _integrate(model: Any, points: int, roots: np.ndarray, x0: np.ndarray, c: np.ndarray,
               h: np.ndarray, param_values: np.ndarray) -> NDArray[np.float64]:
    """States at ``s = j / points`` (j = 1..points) of every interval, (N, points, nx):
    CVODES from `x0` (N, nx) with the control polynomial through `c` (N, d, nu) at `roots`."""
    from .solution.resimulate import _interval_map

    N = x0.shape[0]
    F = _interval_map(model, "cvodes", points, roots).map(N)
    pm = np.tile(np.asarray(param_values, dtype=float).reshape(-1, 1), (1, N))
    X = np.asarray(F(x0.T, c.reshape(N, -1).T, h.reshape(1, -1), pm), dtype=float)
    return X.reshape(model.nx, points, N, order="F").transpose(2, 1, 0)


def _node_controls(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Piecewise-constant controls (N, nu) as values at the N+1 nodes: the line through the
    intervals' midpoints, extrapolated linearly at both ends (N = 1: constant)."""
    if u.shape[0] == 1:
        return np.vstack([u, u])
    mid = 0.5 * (t[:-1] + t[1:])
    out = np.empty((t.size, u.shape[1]))
    for i in range(u.shape[1]):
        out[:, i] = np.interp(t, mid, u[:, i])
        out[0, i] = u[0, i] + (u[0, i] - u[1, i]) * (mid[0] - t[0]) / (mid[1] - mid[0])
        out[-1, i] = u[-1, i] + (u[-1, i] - u[-2, i]) * (t[-1] - mid[-1]) / (mid[-1] - mid[-2])
    return out


def interval_errors(sol: "Solution", points: int = 8) -> NDArray[np.float64]:
    """Estimated relative state error of each interval of `sol`, shape (N,).

    See the module's docstring: the plan's states between its nodes against an accurate
    integration of its controls, scaled by ``1 + max |x_i|``; for piecewise-constant
    controls, also the change the controls' linear interpolation makes.
    """
    model = sol.model
    if model is None:
        raise OCPDefinitionError("`sol` has no model (a loaded solution): cannot estimate errors")
    N = sol.N
    h = np.diff(sol.t)
    s = np.arange(1, points + 1) / points
    t_in = np.minimum(sol.t[:-1, None] + s[None, :] * h[:, None], sol.tf)  # (N, points)
    plan = sol.x_at(t_in.ravel()).reshape(N, points, model.nx)
    if sol.u_points is not None:
        roots, values = sol.u_points
    else:
        roots, values = np.array([0.5]), sol.u[:, None, :]
    from .solution.resimulate import _model_parameters

    pm = _model_parameters(sol)[0]  # the model's parameters as solved (replaced ones included)
    exact = _integrate(model, points, roots, sol.x[:-1], values, h, pm)
    scale = 1.0 + np.abs(sol.x).max(axis=0)
    err = (np.abs(plan - exact) / scale).max(axis=(1, 2))
    if sol.u_points is None:
        err = np.maximum(err, _control_errors(sol, points, exact, scale, pm))
    return np.where(np.isfinite(err), err, np.inf)


def _control_errors(sol: "Solution", points: int, exact: np.ndarray, scale: np.ndarray,
                    pm: np.ndarray) -> NDArray[np.float64]:
    """Each interval's error of piecewise-constant controls, (N,): the accurate integration
    with the controls interpolated linearly between the intervals against `exact` (the
    constant ones), scaled by `scale`."""
    nodes = _node_controls(sol.t, sol.u)
    smooth = _integrate(sol.model, points, np.array([0.0, 1.0]), sol.x[:-1],
                        np.stack([nodes[:-1], nodes[1:]], axis=1), np.diff(sol.t), pm)
    return (np.abs(smooth - exact) / scale).max(axis=(1, 2))


def shooting_errors(sol: "Solution", points: int = 8) -> tuple[NDArray[np.float64],
                                                             NDArray[np.float64]]:
    """The two parts of a shooting plan's error per interval, each shape (N,).

    Returns
    -------
    integration : ndarray
        The plan's states between the nodes (the transcription's integrator) against an
        accurate integration of the same piecewise-constant controls, relative (as
        `interval_errors`): what a higher-order integrator or more substeps removes.
    controls : ndarray
        The change the controls' linear interpolation makes (relative): what only shorter
        intervals remove.
    """
    model = sol.model
    if model is None:
        raise OCPDefinitionError("`sol` has no model (a loaded solution): cannot estimate errors")
    N, h = sol.N, np.diff(sol.t)
    s = np.arange(1, points + 1) / points
    t_in = np.minimum(sol.t[:-1, None] + s[None, :] * h[:, None], sol.tf)
    plan = sol.x_at(t_in.ravel()).reshape(N, points, model.nx)
    from .solution.resimulate import _model_parameters

    pm = _model_parameters(sol)[0]
    exact = _integrate(model, points, np.array([0.5]), sol.x[:-1], sol.u[:, None, :], h, pm)
    scale = 1.0 + np.abs(sol.x).max(axis=0)
    integration = (np.abs(plan - exact) / scale).max(axis=(1, 2))
    controls = _control_errors(sol, points, exact, scale, pm)
    return (np.where(np.isfinite(integration), integration, np.inf),
            np.where(np.isfinite(controls), controls, np.inf))


def refine_shooting(transcription: Any, integration: NDArray[np.float64],
                    controls: NDArray[np.float64], tol: float, control_tol: float,
                    max_split: int) -> Any:
    """The next shooting transcription of ``shooting="order"`` refinement.

    Intervals whose `controls` error exceeds `control_tol` are split into
    ``ceil((e / control_tol) ** (1/2))`` parts (clipped to ``[2, max_split]``: the error of
    constant controls shrinks with h^2). If the `integration` error exceeds `tol` after the
    split (it shrinks with (h/substeps)^4 for RK4), Euler becomes RK4, and RK4 takes as many
    substeps as the worst interval needs (at most `MAX_SUBSTEPS`); CVODES is left as it is.

    Parameters
    ----------
    transcription : MultipleShooting or SingleShooting
    integration, controls : ndarray, shape (N,)
        `shooting_errors` of the last round.
    tol, control_tol : float
    max_split : int

    Returns
    -------
    MultipleShooting or SingleShooting
        A copy with the new mesh, integrator and substeps.
    """
    parts = np.ones(integration.size, dtype=int)
    over = controls > control_tol
    with np.errstate(over="ignore", divide="ignore"):
        need = np.ceil(np.sqrt(controls[over] / control_tol))
    parts[over] = np.clip(np.nan_to_num(need, nan=max_split, posinf=max_split), 2, max_split)
    new = copy.copy(transcription)
    mesh = np.repeat(transcription.mesh / parts, parts)
    if mesh.size != transcription.N:
        new = _with_mesh(transcription, mesh)
    after = integration / parts.astype(float) ** 4  # RK4's error on the shorter intervals
    if transcription.integrator == "cvodes" or not (after > tol).any():
        return new
    if transcription.integrator == "euler":
        new.integrator = "rk4"  # order 1 to order 4 at the cost of 4 evaluations a step
        return new
    with np.errstate(over="ignore", divide="ignore"):
        factor = np.nan_to_num((after.max() / tol) ** 0.25, nan=2.0, posinf=2.0)
    new.substeps = int(min(MAX_SUBSTEPS, max(transcription.substeps + 1,
                                             math.ceil(transcription.substeps * factor))))
    return new


def _progress_line(entry: dict, tol: float, control_tol: float | None, elapsed: float) -> str:
    order = ("" if entry.get("integrator") is None
             else f" ({entry['integrator']}, {entry['substeps']} substep(s))")
    controls = ("" if entry.get("control_error") is None
                else f", controls {entry['control_error']:.2g} (tol {control_tol:.2g})")
    return (f"ocpkit refine: round {entry['round']}, N = {entry['N']}{order}, error "
            f"{entry['max_error']:.2g} (tol {tol:.2g}){controls}, {elapsed:.1f} s")


def refine_mesh(mesh: NDArray[np.float64], errors: NDArray[np.float64], tol: float,
                order: int, max_split: int) -> NDArray[np.float64]:
    """Split the intervals of `mesh` (fractions, (N,)) whose `errors` exceed `tol`.

    An interval with error ``e > tol`` becomes ``ceil((e / tol) ** (1 / order))`` equal
    parts, clipped to ``[2, max_split]``; the others stay. Returns the new fractions.
    """
    parts = np.ones(mesh.size, dtype=int)
    over = errors > tol
    with np.errstate(over="ignore", divide="ignore"):
        need = np.ceil((errors[over] / tol) ** (1.0 / order))
    parts[over] = np.clip(np.nan_to_num(need, nan=max_split, posinf=max_split), 2, max_split)
    return np.repeat(mesh / parts, parts)


def _with_mesh(transcription: "Transcription", mesh: NDArray[np.float64]) -> "Transcription":
    from .transcriptions.base import check_mesh

    new = copy.copy(transcription)
    new.N = int(mesh.size)
    new.mesh = check_mesh(mesh / mesh.sum(), new.N)
    return new


def _with_degree(transcription: "Transcription", degree: int) -> "Transcription":
    new = copy.copy(transcription)
    new.degree = int(degree)
    return new


def solve_refined(ocp: Any, transcription: "Transcription", solver: str,
                  solver_options: Mapping[str, Any] | None, guess: Any, jit: bool,
                  refine: float | Refinement) -> "Solution":
    """`OCP.solve` with mesh refinement (see the module's docstring)."""
    spec = as_refinement(refine)
    if not hasattr(transcription, "mesh"):
        raise OCPDefinitionError(f"`refine` needs a transcription with a mesh, got {transcription!r}")
    tr, history = transcription, []
    sol = None
    status_note = None
    from .transcriptions.shooting import MultipleShooting, SingleShooting

    by_order = (spec.shooting == "order"
                and isinstance(transcription, (MultipleShooting, SingleShooting)))
    control_tol = (spec.control_tol if spec.control_tol is not None else math.sqrt(spec.tol)
                   ) if by_order else None
    started = time.perf_counter()
    for rnd in range(1, spec.max_rounds + 1):
        sol = ocp.solve(tr, solver, solver_options, guess, jit=jit)
        t0 = time.perf_counter()
        control_error = None
        if by_order and sol.success:
            errors, controls = shooting_errors(sol, spec.points)
            control_error = float(controls.max())
        else:
            errors = interval_errors(sol, spec.points) if sol.success else np.full(sol.N, np.inf)
        estimate_time = time.perf_counter() - t0
        worst = float(errors.max())
        history.append({
            "round": rnd, "N": sol.N, "max_error": worst, "iterations": sol.stats.iterations,
            "build_time": sol.stats.build_time, "solve_time": sol.stats.solve_time,
            "estimate_time": estimate_time, "success": bool(sol.success), "cost": sol.cost,
            "warm": rnd > 1, "degree": getattr(tr, "degree", None),
        })
        if by_order:
            history[-1].update(integrator=tr.integrator, substeps=tr.substeps,
                               control_error=control_error)
        elapsed = time.perf_counter() - started
        if spec.progress or (spec.progress is None and elapsed > PROGRESS_AFTER):
            print(_progress_line(history[-1], spec.tol, control_tol, elapsed), file=sys.stderr,
                  flush=True)
        if not sol.success:
            status_note = f"round {rnd} (N = {sol.N}) failed: {sol.message}"
            break
        if worst <= spec.tol and (control_error is None or control_error <= control_tol):
            break
        if spec.max_time is not None and elapsed > spec.max_time:
            status_note = (f"mesh refinement stopped after {elapsed:.1f} s, past `max_time` = "
                           f"{spec.max_time:g} s, at N = {sol.N} (largest relative error "
                           f"{worst:.3g}, tolerance {spec.tol:g})")
            break
        if rnd == spec.max_rounds:
            status_note = (f"mesh refinement did not reach the tolerance {spec.tol:g} within "
                           f"`max_rounds` = {spec.max_rounds}: largest relative error "
                           f"{worst:.3g} at N = {sol.N}")
            break
        if by_order:
            nxt = refine_shooting(tr, errors, controls, spec.tol, control_tol, spec.max_split)
            if nxt.N > spec.max_intervals:
                status_note = (f"mesh refinement stopped at N = {sol.N} (largest relative error "
                               f"{worst:.3g}, controls {control_error:.3g}): the next mesh "
                               f"needs {nxt.N} intervals, more than `max_intervals` = "
                               f"{spec.max_intervals}")
                break
            if nxt.key() == tr.key():  # nothing left to raise (CVODES, or MAX_SUBSTEPS)
                status_note = (f"mesh refinement cannot refine {tr!r} further: largest "
                               f"relative error {worst:.3g} > tolerance {spec.tol:g}")
                break
            tr, guess = nxt, sol
            continue
        degree = getattr(tr, "degree", None)
        if spec.strategy == "degree" and degree is not None and degree < spec.max_degree:
            tr, guess = _with_degree(tr, degree + 1), sol
            continue
        mesh = refine_mesh(tr.mesh, errors, spec.tol, _order(tr), spec.max_split)
        if mesh.size > spec.max_intervals:
            status_note = (f"mesh refinement stopped at N = {sol.N} (largest relative error "
                           f"{worst:.3g} > tolerance {spec.tol:g}): the next mesh needs "
                           f"{mesh.size} intervals, more than `max_intervals` = "
                           f"{spec.max_intervals}")
            break
        tr, guess = _with_mesh(tr, mesh), sol
    sol.stats.mesh_history = history
    if status_note is None:
        sol.message = (f"{sol.message}; mesh refined to a relative error of {history[-1]['max_error']:.2g}"
                       f" <= {spec.tol:g} in {len(history)} round(s), N = {sol.N}"
                       + (f" ({tr.integrator}, {tr.substeps} substep(s); controls "
                          f"{history[-1]['control_error']:.2g} <= {control_tol:.2g})"
                          if by_order else ""))
    else:
        if sol.success:
            sol.status = NOT_MET
        sol.success = False
        sol.message = status_note
    return sol
