"""Turn a solver's raw result into a `Solution`: trajectories, statistics, violated constraints."""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..solution.dae_check import DAE_STATUS, dae_violations
from ..solution.solution import Solution, SolveStats, Violation
from ..solvers.sanitize import restore_nonfinite
from ..solvers.status import named_status
from ..transcriptions.globals import variable_values

if TYPE_CHECKING:
    from ..nlp.builder import NLP

__all__ = ["make_solution", "violations", "SolvedStatement"]


class SolvedStatement(Protocol):
    """What `make_solution` reads of the statement that was solved (`OCP.statement`, a
    `ocpkit.ocp.statement.view.StatementView`, is one).
    """

    @property
    def model(self) -> Any:
        """The `Model` whose states and controls the solution names."""

    @property
    def parameters(self) -> dict[str, np.ndarray]:
        """The parameter values the solve used, by name."""

    @property
    def origin(self) -> tuple:
        """Which statement was solved (`StatementView.origin`), for warm starts."""

VIOLATION_TOL = 1e-6
#: The status of a solve whose cost, constraints or iterate is not finite (IPOPT's word).
NAN_STATUS = "Invalid_Number_Detected"


def violations(nlp: "NLP", w: np.ndarray, g: np.ndarray, bounds,
               tol: float = VIOLATION_TOL) -> tuple[list[Violation], float]:
    """Constraints and bounds violated at ``(w, g)`` by more than `tol`, largest first.

    A NaN or inf in the iterate `w` or in the constraint values `g` counts as an infinite
    violation of that row (``max(0, nan)`` would otherwise read as satisfied), and is
    named as such.

    Returns
    -------
    list of Violation, float
        The violations and the largest violation (0 when everything holds, inf when a
        value is not finite).
    """
    lbx, ubx, lbg, ubg = bounds
    with np.errstate(invalid="ignore"):
        vx = np.maximum(lbx - w, w - ubx)
        vg = np.maximum(lbg - g, g - ubg)
    bad_x, bad_g = ~np.isfinite(w), ~np.isfinite(g)
    if bad_x.any() or bad_g.any():
        vx = np.where(bad_x, np.inf, np.nan_to_num(vx, nan=np.inf))
        vg = np.where(bad_g, np.inf, np.nan_to_num(vg, nan=np.inf))
    worst = max(float(vx.max(initial=0.0)), float(vg.max(initial=0.0)))
    out: list[Violation] = []
    if worst <= tol:  # the common case: nothing to name
        return out, worst
    model = nlp.spec.model
    for i in np.nonzero(vg > tol)[0]:
        name = nlp.row_label(int(i))
        if bad_g[i]:
            name = f"{name} is {_word(g[i])}"
        out.append(Violation(name, float(vg[i])))
    for i in np.nonzero(vx > tol)[0]:
        name = nlp.var_label(int(i), model.state_names, model.control_names)
        if bad_x[i]:
            name = f"{name}: the variable is {_word(w[i])}"
        out.append(Violation(name, float(vx[i])))
    out.sort(key=lambda v: -v.amount)
    return out, worst


def _trajectory(nlp: "NLP", w: np.ndarray, pv: np.ndarray) -> list[np.ndarray]:
    """`NLP.trajectory`, or NaN trajectories when it cannot be evaluated at `w` (an
    integrator that fails on a NaN state): the solution then reports, not raises.
    """
    try:
        return nlp.trajectory(w, pv)
    except RuntimeError:
        return [np.full(nlp.traj.size_out(i), np.nan) for i in range(nlp.traj.n_out())]


def _word(value: float) -> str:
    return "NaN" if np.isnan(value) else "inf"


def feasibility_note(nlp: Any, success: bool) -> str:
    """What a solve's message adds when the NLP has no objective (``f`` is zero): a
    feasibility problem, and on failure a hint (a solver may stall without a cost to go
    down, IPOPT with ``Search_Direction_Becomes_Too_Small``); else ``""``.
    """
    f = getattr(nlp, "f", None)
    if f is None or not hasattr(f, "is_zero") or not f.is_zero():
        return ""
    if success:
        return "; no objective: a feasibility problem, this is one feasible point of many"
    return ("; the problem has no objective (a feasibility problem, `OCP.minimize` was not "
            "called): a solver can stall without a cost to decrease; minimize a small "
            "regularization such as running=lambda x, u: 1e-6 * u['name'] ** 2, or check "
            "that the constraints can hold")


def make_solution(statement: SolvedStatement, nlp: "NLP", res: dict | None, stats: dict,
                  error: str | None, w0: np.ndarray, bounds, pv: np.ndarray, solve_time: float,
                  build_time: float) -> Solution:
    """Assemble the `Solution` of one solve (also of a failed or crashed one)."""
    model = statement.model
    if res is not None:
        w = np.asarray(res["x"]).ravel()
        g = np.asarray(res["g"]).ravel()
        cost = float(np.asarray(res["f"]).reshape(-1)[0])
        if nlp.preset is not None and nlp.preset.nan_sentinel:  # its NaN-safe cost
            g, cost = restore_nonfinite(g), float(restore_nonfinite(np.array([cost]))[0])
        lam_x = np.asarray(res["lam_x"]).ravel()
        lam_g = np.asarray(res["lam_g"]).ravel()
    else:
        w, lam_x, lam_g = w0, None, None
        g = np.full(nlp.maps.ng, np.nan)
        cost = float("nan")
    N = nlp.transcription.N
    if nlp.picks is not None:  # states, controls and tf are plain variables
        vals = w[nlp.picks]
        nX = model.nx * (N + 1)
        x = vals[:nX].reshape(N + 1, model.nx)
        u = vals[nX:nX + model.nu * N].reshape(N, model.nu)
        tf = float(vals[-1])
    else:
        outs = _trajectory(nlp, w, pv)
        x = np.asarray(outs[0]).T.reshape(N + 1, model.nx)
        u = np.asarray(outs[1]).T.reshape(N, model.nu)
        tf = float(outs[2].reshape(-1)[0])
    u_points = None
    if nlp.control_roots is not None:
        d = nlp.control_roots.size
        vals = np.asarray(outs[3]).T.reshape(N, d, model.nu)
        u_points = (nlp.control_roots.copy(), vals)
    t = tf * nlp.node_tau
    found, worst = violations(nlp, w, g, bounds) if res is not None else ([], float("nan"))
    if res is not None and not np.isfinite(cost):
        found.insert(0, Violation(f"the cost is {_word(cost)}", float("inf")))
        worst = float("inf")
    found = list(stats.get("nonfinite", ())) + found  # from the start-point guard
    if found and not np.isfinite(found[0].amount):
        worst = float("inf")
    finite = res is not None and bool(np.isfinite(cost) and np.isfinite(worst))
    success = bool(stats.get("success", False)) and error is None and finite
    # a solver that returns a number (fatrop) has its unified status, a word
    status = nlp.preset.status(stats, "exception" if error else "unknown")
    raw_status = status
    if res is not None and error is None and not success:  # fatrop's catch-all, named
        status = named_status(status, nlp.preset.plugin, nlp.options or {},
                              int(stats.get("iter_count", 0)), worst)
    if res is not None and not finite:  # whatever the solver said
        status = NAN_STATUS
    if error is not None:
        message = f"the solver raised an error: {error.strip().splitlines()[-1]}"
    elif stats.get("not_started"):  # `ocpkit.ocp.session.guard.over_constrained`
        message = f"{nlp.preset.name} was not started: {stats['not_started']}"
    elif stats.get("guard"):
        shown = "; ".join(str(v) for v in found[:8])
        message = (f"{nlp.preset.name} was not started: NaN or inf at the start point"
                   + (f"; {shown}" if found else ""))
    elif success:
        message = (f"{nlp.preset.name} converged ({status}) "
                   f"in {stats.get('iter_count', 0)} iterations")
    else:
        shown = "; ".join(str(v) for v in found[:8])
        more = f" and {len(found) - 8} more" if len(found) > 8 else ""
        said = f" ({nlp.preset.name}: {raw_status})" if raw_status != status else ""
        message = (f"{nlp.preset.name} did not converge: {status}{said} after "
                   f"{stats.get('iter_count', 0)} iterations"
                   + (f"; violated: {shown}{more}" if found else ""))
    message += feasibility_note(nlp, success)
    sizes = nlp.sizes()
    st = SolveStats(
        iterations=int(stats.get("iter_count", 0)), solve_time=solve_time, build_time=build_time,
        max_violation=worst, solver=nlp.preset.name, transcription=repr(nlp.transcription), **sizes,
        objective_scale=float(stats.get("objective_scale", 1.0)),
    )
    sol = Solution(
        t=t, x=x, u=u, tf=tf, cost=cost, success=success, status=status, message=message,
        stats=st, state_names=model.state_names, control_names=model.control_names,
        violations=found, params=statement.parameters, model=model, u_points=u_points,
        _w=w, _lam_x=lam_x, _lam_g=lam_g, _layout=nlp.layout, _problem=(nlp.spec, pv),
        _origin=statement.origin, _nlp=weakref.ref(nlp), variables=variable_values(nlp, w),
    )
    nz = getattr(model, "nz", 0)
    if success and nz:  # a DAE: a root of g at every node, not only
        _check_algebraic_roots(sol)  # where the transcription placed z
    return sol


def _check_algebraic_roots(sol: Solution) -> None:
    """Withdraw the success of a DAE plan whose algebraic equations have no regular root
    at some node (`ocpkit.ocp.solution.dae_check`).
    """
    found = dae_violations(sol)
    if not found:
        return
    sol.success = False
    sol.status = DAE_STATUS
    sol.violations = found + list(sol.violations)
    sol.stats.max_violation = max([sol.stats.max_violation] + [v.amount for v in found])
    shown = "; ".join(str(v) for v in found[:8])
    more = f" and {len(found) - 8} more" if len(found) > 8 else ""
    sol.message = (f"{sol.stats.solver} converged, but the plan is not a solution of the DAE: "
                   f"{shown}{more}")
