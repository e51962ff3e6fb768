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
many as the method's order (`Transcription.error_order`) says are needed (at least 2, at
most `Refinement.max_split`), or (``strategy="degree"``, `Transcription.with_degree`) the
collocation degree rises first;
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
from .refine_shooting import (
    PROGRESS_AFTER,
    SHOOTING_STRATEGIES,
    _integrate,
    control_errors,
    progress_line,
    refine_shooting,
    shooting_errors,
)
from .statement.view import StatementOwner
from .transcriptions.base import Transcription

if TYPE_CHECKING:
    from .solution.solution import Solution
    from .solvers.base import Solver

__all__ = ["Refinement", "as_refinement", "interval_errors", "refine_mesh", "solve_refined",
           "NOT_MET", "STRATEGIES", "SHOOTING_STRATEGIES", "shooting_errors", "refine_shooting"]

#: The status of a refined solution whose tolerance was not met within the limits.
NOT_MET = "mesh_tolerance_not_met"
#: How a round refines: split intervals, or raise the collocation degree first.
STRATEGIES = ("split", "degree")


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
                f"`strategy` must be one of {', '.join(map(repr, STRATEGIES))}, "
                f"got {self.strategy!r}")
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
        err = np.maximum(err, control_errors(sol, points, exact, scale, pm))
    return np.where(np.isfinite(err), err, np.inf)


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


def solve_refined(ocp: StatementOwner, transcription: Transcription, solver: str | Solver,
                  solver_options: Mapping[str, Any] | None, guess: Any, jit: bool | str,
                  refine: float | Refinement) -> "Solution":
    """`OCP.solve` with mesh refinement (see the module's docstring)."""
    spec = as_refinement(refine)
    if not isinstance(transcription, Transcription):
        raise OCPDefinitionError(
            f"`refine` needs a transcription with a mesh, got {transcription!r}")
    tr, history = transcription, []
    sol = None
    status_note = None
    from .transcriptions.shooting import MultipleShooting, SingleShooting

    by_order = (spec.shooting == "order"
                and isinstance(transcription, (MultipleShooting, SingleShooting)))
    control_tol = (spec.control_tol if spec.control_tol is not None else math.sqrt(spec.tol)
                   ) if by_order else None
    started = time.perf_counter()
    # each mesh is solved once: a background compile (jit="auto") would never pay
    jit = False if jit == "auto" else jit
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
            "warm": rnd > 1, "degree": tr.degree,
        })
        if by_order:
            assert isinstance(tr, (MultipleShooting, SingleShooting))  # kept by_order
            history[-1].update(integrator=tr.integrator, substeps=tr.substeps,
                               control_error=control_error)
        elapsed = time.perf_counter() - started
        if spec.progress or (spec.progress is None and elapsed > PROGRESS_AFTER):
            print(progress_line(history[-1], spec.tol, control_tol, elapsed), file=sys.stderr,
                  flush=True)
        if not sol.success:
            status_note = f"round {rnd} (N = {sol.N}) failed: {sol.message}"
            break
        # A control error is measured by_order only, where control_tol is set.
        if worst <= spec.tol and (control_error is None or (
                control_tol is not None and control_error <= control_tol)):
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
            assert control_tol is not None  # set with by_order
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
        degree = tr.degree
        if spec.strategy == "degree" and degree is not None and degree < spec.max_degree:
            tr, guess = tr.with_degree(degree + 1), sol
            continue
        mesh = refine_mesh(tr.mesh, errors, spec.tol, tr.error_order, spec.max_split)
        if mesh.size > spec.max_intervals:
            status_note = (f"mesh refinement stopped at N = {sol.N} (largest relative error "
                           f"{worst:.3g} > tolerance {spec.tol:g}): the next mesh needs "
                           f"{mesh.size} intervals, more than `max_intervals` = "
                           f"{spec.max_intervals}")
            break
        tr, guess = tr.with_mesh(mesh), sol
    assert sol is not None  # max_rounds >= 1: one round at least
    sol.stats.mesh_history = history
    if status_note is None:
        shooting_note = ""
        if by_order:
            assert isinstance(tr, (MultipleShooting, SingleShooting))  # kept by_order
            shooting_note = (f" ({tr.integrator}, {tr.substeps} substep(s); controls "
                             f"{history[-1]['control_error']:.2g} <= {control_tol:.2g})")
        sol.message = (
            f"{sol.message}; mesh refined to a relative error of {history[-1]['max_error']:.2g}"
            f" <= {spec.tol:g} in {len(history)} round(s), N = {sol.N}" + shooting_note)
    else:
        if sol.success:
            sol.status = NOT_MET
        sol.success = False
        sol.message = status_note
    return sol
