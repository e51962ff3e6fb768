"""Shooting's part of mesh refinement (`ocpkit.ocp.refine`): its two errors, and the next mesh.

A shooting plan's error between its nodes has two parts (`shooting_errors`): the
integrator's (the plan's states against an accurate integration of its own
piecewise-constant controls), which a higher order removes without new variables, and the
controls' (the change their linear interpolation makes), which only shorter intervals
remove. `refine_shooting` raises the order for the first (Euler to RK4, then RK4 substeps)
and splits only the intervals that the second needs split. The accurate integrations
(CVODES) behind both, and behind `ocpkit.ocp.refine.interval_errors`, are here too.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import OCPDefinitionError
from .transcriptions.base import check_mesh

if TYPE_CHECKING:
    from .solution.solution import Solution

__all__ = ["SHOOTING_STRATEGIES", "PROGRESS_AFTER", "MAX_SUBSTEPS", "control_errors",
           "shooting_errors", "refine_shooting", "progress_line"]

#: How a round refines a shooting transcription (`Refinement.shooting`).
SHOOTING_STRATEGIES = ("order", "split")
#: Seconds after which a refinement prints its rounds (``Refinement(progress=None)``).
PROGRESS_AFTER = 5.0
#: The most RK4 substeps ``shooting="order"`` raises the integrator to.
MAX_SUBSTEPS = 16


def _integrate(model: Any, points: int, roots: np.ndarray, x0: np.ndarray, c: np.ndarray,
               h: np.ndarray, param_values: np.ndarray) -> NDArray[np.float64]:
    """States at ``s = j / points`` (j = 1..points) of every interval, (N, points, nx):
    CVODES from `x0` (N, nx) with the control polynomial through `c` (N, d, nu) at `roots`.
    """
    from .solution.resimulate import _interval_map

    N = x0.shape[0]
    F = _interval_map(model, "cvodes", points, roots).map(N)
    pm = np.tile(np.asarray(param_values, dtype=float).reshape(-1, 1), (1, N))
    X = np.asarray(F(x0.T, c.reshape(N, -1).T, h.reshape(1, -1), pm), dtype=float)
    return X.reshape(model.nx, points, N, order="F").transpose(2, 1, 0)


def _node_controls(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Piecewise-constant controls (N, nu) as values at the N+1 nodes: the line through the
    intervals' midpoints, extrapolated linearly at both ends (N = 1: constant).
    """
    if u.shape[0] == 1:
        return np.vstack([u, u])
    mid = 0.5 * (t[:-1] + t[1:])
    out = np.empty((t.size, u.shape[1]))
    for i in range(u.shape[1]):
        out[:, i] = np.interp(t, mid, u[:, i])
        out[0, i] = u[0, i] + (u[0, i] - u[1, i]) * (mid[0] - t[0]) / (mid[1] - mid[0])
        out[-1, i] = u[-1, i] + (u[-1, i] - u[-2, i]) * (t[-1] - mid[-1]) / (mid[-1] - mid[-2])
    return out


def control_errors(sol: "Solution", points: int, exact: np.ndarray, scale: np.ndarray,
                    pm: np.ndarray) -> NDArray[np.float64]:
    """Each interval's error of piecewise-constant controls, (N,): the accurate integration
    with the controls interpolated linearly between the intervals against `exact` (the
    constant ones), scaled by `scale`.
    """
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
    controls = control_errors(sol, points, exact, scale, pm)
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
        The last round's transcription.
    integration, controls : ndarray, shape (N,)
        `shooting_errors` of the last round.
    tol : float
        The integration error the refinement aims at.
    control_tol : float
        The control error above which an interval is split.
    max_split : int
        The most parts an interval is split into in one round.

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
        new.N = int(mesh.size)
        new.mesh = check_mesh(mesh / mesh.sum(), new.N)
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


def progress_line(entry: dict, tol: float, control_tol: float | None, elapsed: float) -> str:
    """One round of a refinement for stderr: round, N, integrator, errors, elapsed time."""
    order = ("" if entry.get("integrator") is None
             else f" ({entry['integrator']}, {entry['substeps']} substep(s))")
    controls = ("" if entry.get("control_error") is None
                else f", controls {entry['control_error']:.2g} (tol {control_tol:.2g})")
    return (f"ocpkit refine: round {entry['round']}, N = {entry['N']}{order}, error "
            f"{entry['max_error']:.2g} (tol {tol:.2g}){controls}, {elapsed:.1f} s")
