"""The solver instances and records behind `ocpkit.controllers.MPC`.

The warm-start instance of a re-plan (`warm_solver`: warm-start settings, the iteration and
time budgets), the bounds with the measured state (`MeasuredBounds`), the checks of a
re-plan's result (`finite_result`, `worst_violation`), what a failed re-plan applies and
records (`failed_replan`, `MPCFailure`), the sampling time (`sampling_time_of`), and the
choices MPC takes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .._casadi.fastcall import PinnedCall
from .._validation import check_bool, check_int, check_jit, check_positive
from ..errors import DimensionError, OCPDefinitionError, OptionError
from ..ocp.nlp.autojit import switch_when_ready
from ..ocp.nlp.built import NLP
from ..ocp.session.guess import resolve_guess, straight_line_guess
from ..ocp.solvers.base import Solver, derivative_options, thawed
from ..ocp.solvers.quiet import build_nlpsol, no_banner
from ..ocp.solvers.registry import budget_options
from ..ocp.solvers.sanitize import all_finite
from ..ocp.solvers.scaling import wrap_call
from ..ocp.transcriptions.base import Transcription
from ..ocp.transcriptions.globals import fill_start
from .rti import CONVEXIFY, RealTimeIteration

__all__ = ["MPCFailure", "ON_FAILURE", "WARM_STARTS", "MeasuredBounds", "warm_solver",
           "failed_replan", "sampling_time_of", "check_choices", "check_time_parameter",
           "active_only", "finite_result", "worst_violation", "check_arguments",
           "REAL_TIME_QPSOL", "real_time_options", "warm_caller", "cold_start"]

#: The QP solver of real-time iterations unless the options name one: CasADi's own active-set
#: solver, quiet, and compiled whole with ``jit=True`` (P3: 0.75 ms a step, against 6.7 ms
#: with qpOASES and its licence banner at every build).
REAL_TIME_QPSOL = "qrqp"

#: What `MPC` applies when a re-plan fails.
ON_FAILURE = ("shift", "iterate", "raise")
#: How `MPC` starts a re-plan from the last plan.
WARM_STARTS = ("shift", "primal", "cold")
@dataclass(frozen=True)
class MPCFailure:
    """One failed re-plan.

    Attributes
    ----------
    t : float
        Time of the call [s].
    status : str
        The solver's status (or ``"exception"``, ``"non-finite"``).
    message : str
    applied : str
        What was applied instead: ``"shifted plan"``, ``"iterate"`` or ``"initial guess"``.
    """

    t: float
    status: str
    message: str
    applied: str


def failed_replan(t: float, status: str, message: str, on_failure: str, shifted: Any,
                  res: dict | None, finite: bool, w0: NDArray[np.float64],
                  u0_cols: NDArray[np.int64]) -> tuple[NDArray[np.float64], MPCFailure]:
    """The control a failed re-plan applies and its `MPCFailure`: with
    ``on_failure="shift"`` the `shifted` last plan's (where there is one), else the
    solver's finite iterate `res`, else the start point `w0`; `u0_cols` are the first
    control's variables.
    """
    if on_failure == "shift" and shifted is not None:
        u, applied = shifted[u0_cols].copy(), "shifted plan"
    elif res is not None and finite:
        u, applied = res["x"][u0_cols].copy(), "iterate"
    else:
        u, applied = w0[u0_cols].copy(), "initial guess"
    return u, MPCFailure(t, status, message, applied)


def check_arguments(ocp: Any, sampling_time: Any, max_iter: Any, max_time: Any,
                    real_time: Any, budget_tol: Any, jit: Any) -> None:
    """Check the arguments of `MPC` that the NLP build does not, before anything is built.

    Raises
    ------
    TypeError
        `ocp` is no OCP; `max_iter` is no integer; `real_time` is no bool; `jit` is none
        of True, False, "auto" (`OptionError`, a `TypeError`).
    ValueError
        `sampling_time` or `max_time` is not a finite number > 0, `max_iter` < 1, or
        `budget_tol` is not a finite number >= 0.
    """
    from ..ocp.problem import OCP

    if not isinstance(ocp, OCP):
        raise TypeError(f"`ocp` must be an ocpkit OCP, got {type(ocp).__name__}")
    if ocp.model.nu == 0:
        raise OCPDefinitionError(
            f"`ocp` has a model with no controls ({ocp.model.name!r}, nu = 0): MPC applies "
            "a control, so it needs at least one; solve the OCP itself instead")
    if sampling_time is not None:
        check_positive(sampling_time, "sampling_time")
    if max_iter is not None:
        check_int(max_iter, "max_iter", 1)
        if max_iter > 2 ** 31 - 1:  # IPOPT refused it only at the build, in raw CasADi text
            raise ValueError(f"`max_iter` must be <= 2**31 - 1 (the solvers count iterations "
                             f"in 32 bits), got {max_iter:,}")
    if max_time is not None:
        check_positive(max_time, "max_time")
    check_bool(real_time, "real_time")
    check_positive(budget_tol, "budget_tol", strict=False)
    check_jit(jit, "jit")


def check_choices(transcription: Any, on_failure: Any, warm_start: Any) -> None:
    """Refuse cubic controls (their first coefficient is not the control `MPC` applies) and
    an unknown `on_failure` or `warm_start` (ValueError).
    """
    if isinstance(transcription, Transcription) and transcription.controls == "cubic":
        raise OCPDefinitionError(
            "`transcription` has controls='cubic', whose first coefficient is not the "
            "control at the horizon's start that MPC applies; use controls='linear' "
            "(its first coefficient is u(0)) or 'constant'")
    if on_failure not in ON_FAILURE:
        raise ValueError(f"`on_failure` must be one of {ON_FAILURE}, got {on_failure!r}")
    if warm_start not in WARM_STARTS:
        raise ValueError(f"`warm_start` must be one of {WARM_STARTS}, got {warm_start!r}")


def check_time_parameter(ocp: Any, time_parameter: str | None) -> None:
    """`time_parameter`, if given, must name a scalar parameter of `ocp` (`OptionError`,
    `DimensionError`).
    """
    if time_parameter is None:
        return
    if time_parameter not in ocp.parameters:
        raise OptionError(f"`time_parameter` {time_parameter!r} is not a parameter of "
                          f"the OCP (declared: {sorted(ocp.parameters)})")
    if ocp.parameters[time_parameter].size != 1:
        raise DimensionError(f"`time_parameter` {time_parameter!r} must be a scalar")


def sampling_time_of(sampling_time: float | None, ocp: Any, transcription: Any) -> float:
    """An `MPC`'s sampling time [s]: `sampling_time` checked (finite, > 0, within the
    horizon: `check_within_horizon`), or by default the first interval of a fixed horizon.

    Raises
    ------
    ValueError
        No `sampling_time` for a free horizon, or one out of range.
    """
    horizon, tf = ocp.horizon, ocp.statement.tf_guess
    if sampling_time is None:
        if horizon.free:
            raise ValueError("`sampling_time` is required with a free horizon")
        sampling_time = tf * float(transcription.mesh[0])
    if not (np.isfinite(sampling_time) and sampling_time > 0):
        raise ValueError(f"`sampling_time` must be > 0 [s], got {sampling_time!r}")
    check_within_horizon(sampling_time, horizon, tf)
    return float(sampling_time)


def check_within_horizon(sampling_time: float, horizon: Any, tf: float | None = None) -> None:
    """`sampling_time` must not pass the horizon: a plan covers ``[t, t + tf]`` only, and
    holding its first control past that drives the state anywhere.

    Parameters
    ----------
    sampling_time : float
        The MPC's sampling time [s], finite and > 0.
    horizon : FixedTime or FreeTime or ParametricTime
        The OCP's horizon.
    tf : float, optional
        The horizon's current value [s] (a `ParametricTime`'s parameter, a free horizon's
        guess); default: the horizon's own ``tf`` or guess.

    Raises
    ------
    ValueError
        A fixed horizon shorter than `sampling_time`; a free one whose upper bound or guess
        is.
    """
    ts = float(sampling_time)
    if not horizon.free:
        value = float(horizon.tf if tf is None else tf)
        if ts > value * (1 + 1e-12):
            raise ValueError(
                f"`sampling_time` must be <= the horizon tf = {value:g} s (a plan covers "
                f"one horizon), got {ts:g} s")
        return
    upper, guess = float(horizon.upper), float(horizon.guess if tf is None else tf)
    if ts > upper * (1 + 1e-12):
        raise ValueError(
            f"`sampling_time` must be <= the free horizon's upper bound {upper:g} s (no plan "
            f"covers more), got {ts:g} s")
    if ts > guess * (1 + 1e-12):
        raise ValueError(
            f"`sampling_time` must be <= the free horizon's guess {guess:g} s (the first plan "
            f"covers about that long; raise FreeTime(guess=) if plans are longer), "
            f"got {ts:g} s")


def check_unchanged(ocp: Any, version: int) -> None:
    """Refuse a re-plan of an OCP that changed (a constraint, a cost, a bound) after the
    MPC built its NLP: the NLP would silently ignore the change.
    """
    if ocp.statement.version != version:
        raise OCPDefinitionError(
            "`ocp` changed after the MPC was made (a constraint, cost, bound or state was "
            "added or set): the MPC's NLP does not have it; make a new MPC from the OCP "
            "(`MPC.set_parameter` changes parameters without a rebuild)")


def _merge(base: dict, extra: Mapping) -> dict:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out.get(k, {}), v) if isinstance(v, Mapping) else v
    return out


def active_only(lam: NDArray[np.float64], rtol: float = 1e-6) -> NDArray[np.float64]:
    """`lam` with the multipliers below `rtol` of the largest set to zero."""
    out = lam.copy()
    out[np.abs(out) < rtol * max(1.0, float(np.abs(out).max(initial=0.0)))] = 0.0
    return out


def warm_solver(nlp: NLP, max_iter: int | None, max_time: float | None) -> ca.Function:
    """A second instance of `nlp`'s solver for warm re-plans: the solver's warm-start and
    re-plan settings (`Solver.replan_options`) under the user's options, the
    budget over them (`Solver.iteration_option`, `Solver.time_option`), with the first
    instance's derivative functions where the solver takes them (`Solver.warm_derivatives`).
    """
    spec = nlp.preset
    plugin = spec.plugin
    warm = {plugin: spec.replan_options(nlp.options)}
    opts = _merge(warm if warm[plugin] else {}, nlp.options)
    opts = _merge(opts, budget_options(spec, max_iter, max_time))
    opts.update(derivative_options(nlp.solver, spec.warm_derivatives))
    return build_nlpsol(nlp.solver.name() + "_mpc", spec, nlp.source, opts)  # no banner


def finite_result(res: dict) -> bool:
    """Whether a solver result's iterate, cost and constraints are finite, fatrop's NaN-safe
    cost sentinel (`ocpkit.ocp.solvers.sanitize`) counting as NaN.
    """
    return all(all_finite(res[k]) for k in ("x", "f", "g"))


def worst_violation(res: dict, bounds: tuple) -> float:
    """Largest violation of a bound or constraint at the solver's returned point."""
    lbx, ubx, lbg, ubg = bounds
    w, g = res["x"], res["g"]
    return max(float(np.maximum(lbx - w, w - ubx).max(initial=0.0)),
               float(np.maximum(lbg - g, g - ubg).max(initial=0.0)))


class MeasuredBounds:
    """The solver's ``lbx, ubx, lbg, ubg`` of an MPC re-plan from the measured state.

    The OCP's own numbers (`StatementView.bounds_key`) are assembled by `assemble`
    (``NLP.maps.bounds``) again only when they changed since the last call; node 0's states
    are left free and fixed by their initial rows to the measurement.

    Parameters
    ----------
    ocp : OCP
    assemble : callable
        ``NLPMaps.bounds``.
    x0_cols : ndarray of int, shape (nx,)
        Node 0's state variables.
    x0_rows, x0_idx : ndarray of int
        The initial-state rows and the state each fixes.
    """

    def __init__(self, ocp: Any, assemble: Any, x0_cols: NDArray[np.int64],
                 x0_rows: NDArray[np.int64], x0_idx: NDArray[np.int64]) -> None:
        self.ocp, self.assemble = ocp, assemble
        self.x0_cols, self.x0_rows, self.x0_idx = x0_cols, x0_rows, x0_idx
        self._cache: tuple | None = None  # (key, lbx, ubx, lbg, ubg)

    def __call__(self, x: NDArray[np.float64]) -> tuple[np.ndarray, ...]:
        """Bounds for the measured state `x`, shape (nx,); fresh ``lbg, ubg`` per call."""
        st = self.ocp.statement
        key = st.bounds_key()
        if self._cache is None or self._cache[0] != key:
            (x_lb, x_ub), (u_lb, u_ub), horizon = st.state_bounds, st.control_bounds, st.horizon
            lbx, ubx, lbg, ubg = self.assemble(
                (x_lb, x_ub), (u_lb, u_ub), (horizon.lower, horizon.upper),
                dict.fromkeys(range(st.model.nx), 0.0), st.final,
                v_bounds=st.variable_bounds)
            lbx[self.x0_cols], ubx[self.x0_cols] = -np.inf, np.inf
            self._cache = (key, lbx, ubx, lbg, ubg)
        _, lbx, ubx, lbg, ubg = self._cache
        lbg, ubg = lbg.copy(), ubg.copy()  # each plan keeps its own
        lbg[self.x0_rows], ubg[self.x0_rows] = x[self.x0_idx], x[self.x0_idx]
        return lbx, ubx, lbg, ubg


def real_time_options(solver_options: Mapping[str, Any] | None,
                      solver: Solver | None = None) -> dict[str, Any]:
    """The sqpmethod options of a real-time `MPC`: `solver_options` over the solver's
    `Solver.real_time_defaults` (without a `solver`: ``qpsol`` set to `REAL_TIME_QPSOL`
    unless they name one); the user's choices are kept as given.
    """
    base = {"qpsol": REAL_TIME_QPSOL} if solver is None else thawed(solver.real_time_defaults)
    return {**base, **dict(solver_options or {})}


def warm_caller(nlp: NLP, real_time: bool, max_iter: int | None, max_time: float | None,
                jit: bool | str) -> tuple[Any, Any]:
    """``(solver, caller)`` of an `MPC`'s warm re-plans.

    Parameters
    ----------
    nlp : NLP
        The MPC's built NLP (measured initial state).
    real_time : bool
        Real-time iterations: the SQP step as one function (`RealTimeIteration`; the solver
        is then None) when the convexification allows it, else a second solver instance.
    max_iter : int or None
        The iteration budget of a re-plan (real-time iterations: the steps; set by `MPC`).
    max_time : float or None
        The wall-time budget of a re-plan [s], for a solver that has one.
    jit : bool or "auto"
        Compile the functions (`ocpkit._casadi.jit`; ``"auto"``: in the background).

    Returns
    -------
    (casadi.Function or None, callable)
        The caller raises `ocpkit.ocp.solvers.watchdog.SolverHang` when a solve that can
        spin forever (`NLP.watchdog_reason`) is stopped.
    """
    opts = nlp.options
    # an eigenvalue convexification computed by ocpkit (`ocpkit.ocp.solvers.convexify`)
    # leaves "none" in the options: its steps are the SQP solver's own, not `RealTimeIteration`'s
    eigen = getattr(opts.get("hess_lag"), "convexify", None) is not None
    if real_time and not eigen and opts.get("convexify_strategy", "regularize") in CONVEXIFY:
        assert max_iter is not None  # real-time iterations: 1 unless given (MPC.__init__)
        rti = RealTimeIteration(
            nlp.w, nlp.p, nlp.f, nlp.g, qpsol=opts.get("qpsol", "qpoases"),
            qpsol_options=opts.get("qpsol_options"),
            convexify=opts.get("convexify_strategy", "regularize"),
            margin=float(opts.get("convexify_margin", 1e-7)), steps=max_iter, jit=jit)
        return None, nlp.watched(rti)
    warm = warm_solver(nlp, max_iter, max_time)
    with no_banner():  # under the watchdog where the NLP needs it (`NLP.watched`)
        return warm, nlp.watched(wrap_call(PinnedCall(warm), nlp.scaling))


def switch_compiled(nlp: NLP, cold: NLP, warm: Any, warm_call: Any, max_iter: int | None,
                    max_time: float | None) -> tuple[Any, Any, Any] | None:
    """``jit="auto"``: start or poll the background compile of an `MPC`'s NLPs (`nlp`, and
    `cold` when the cold solver is another) and, once a library is ready, the re-plan
    callers rebuilt on it: ``(warm solver, warm caller, cold caller)`` (`warm` and
    `warm_call` as they are when `warm` is None: real-time iterations switch their step
    function themselves), else None. Never waits; nothing once there is nothing to compile.
    """
    if nlp.compiling is None and cold.compiling is None:
        return None
    switched = switch_when_ready(nlp)
    if cold is not nlp:
        switched = switch_when_ready(cold) or switched
    if not switched:
        return None
    solver, caller = (warm_caller(nlp, False, max_iter, max_time, False) if warm is not None
                      else (warm, warm_call))
    with no_banner():
        return solver, caller, wrap_call(PinnedCall(cold.solver), cold.scaling)


def cold_start(statement: Any, nlp: NLP, guess: Any, x: NDArray[np.float64],
               pv: NDArray[np.float64], x0_cols: NDArray[np.int64]) -> tuple[np.ndarray, dict]:
    """Start of an `MPC`'s cold re-plan from the measured state `x`.

    Parameters
    ----------
    statement : StatementView
        The OCP's statement (`OCP.statement`).
    nlp : NLP
        The MPC's built NLP.
    guess : Solution or dict or None
        The MPC's `guess`; None: the straight line from `x` to the final state.
    x : ndarray, shape (nx,)
        The measured state.
    pv : ndarray, shape (np,)
        The NLP's parameter values (for the carried copies, `fill_start`).
    x0_cols : ndarray of int, shape (nx,)
        The columns of the node-0 states in the NLP's variables.

    Returns
    -------
    (ndarray, shape (nw,), dict)
        The start vector, with the design variables at their guesses and the carried copies
        (`ocpkit.ocp.transcriptions.globals.fill_start`) computed from it, and no duals.
    """
    if guess is not None:
        return statement.start(nlp, guess)
    m, tau = nlp.maps, nlp.node_tau
    nx, nu = statement.model.nx, statement.model.nu
    g = straight_line_guess(dict(enumerate(x.tolist())), statement.final, statement.state_bounds,
                            statement.control_bounds, statement.tf_guess)
    g = statement.repair_guess(resolve_guess(None, g, tau, nx, nu), nlp.spec, tau)
    w0 = np.zeros(m.nw)
    if m.x_idx.size:
        w0[m.x_idx] = g.X(m.x_tau)
    w0[m.u_idx] = g.U(m.u_tau)
    w0[m.tf_idx] = g.tf
    w0[x0_cols] = x
    fill_start(nlp, w0, statement.variable_guess, pv)
    return w0, {}
