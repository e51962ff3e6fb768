"""The solver instances and records behind `ocpkit.controllers.MPC`.

The warm-start instance of a re-plan (`warm_solver`: warm-start settings, the iteration and
time budgets), the bounds with the measured state (`MeasuredBounds`), the checks of a
re-plan's result (`finite_result`, `worst_violation`), what a failed re-plan records
(`MPCFailure`), and the choices MPC takes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .._validation import check_bool, check_int, check_positive
from ..errors import OCPDefinitionError, OptionError
from ..ocp.nlp.built import NLP, WARM_OPTIONS, _derivative_options
from ..ocp.solvers.sanitize import all_finite

__all__ = ["MPCFailure", "ON_FAILURE", "WARM_STARTS", "LIMITED", "MPC_WARM_OPTIONS",
           "IPOPT_WARM_MU_PER_TOL", "MeasuredBounds", "warm_solver", "active_only",
           "finite_result", "worst_violation", "check_arguments"]

#: What `MPC` applies when a re-plan fails.
ON_FAILURE = ("shift", "iterate", "raise")
#: How `MPC` starts a re-plan from the last plan.
WARM_STARTS = ("shift", "primal", "cold")
#: sqpmethod's, IPOPT's and fatrop's statuses for a spent iteration or time budget.
LIMITED = ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded",
           "Maximum_CpuTime_Exceeded", "SOLVER_RET_LIMITED")
# Warm-start settings of the re-plans over `ocpkit.ocp.nlp.built.WARM_OPTIONS`. fatrop, which
# takes no multipliers, with a barrier parameter of 1e-4 rather than 1e-6 on the P3 MPC in
# wind: 648 iterations in 99 re-plans against 797, at most 27 a step against 68 (95th
# percentile of the step time 6 ms against 18 ms), the median 5 iterations against 4.
MPC_WARM_OPTIONS = {"fatrop": {"mu_init": 1e-4}}
# IPOPT re-plans start at the barrier parameter they end at, a tenth of the tolerance
# (1e-9 at the default 1e-8), rather than `WARM_OPTIONS`' 1e-6: the barrier problem need not
# be solved at 1e-6 first. P3 MPC in wind, 99 re-plans: median 2 iterations against 3
# (never fewer than 3 at 1e-6, 1e-7 or 1e-8), median step 1.48 ms against 1.75 with jit;
# the same closed loop (final error 0.162, closest approach 3.092 m), no failed step.
IPOPT_WARM_MU_PER_TOL = 0.1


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


def check_arguments(ocp: Any, sampling_time: Any, max_iter: Any, max_time: Any,
                    real_time: Any, budget_tol: Any, jit: Any) -> None:
    """Check the arguments of `MPC` that the NLP build does not, before anything is built.

    Raises
    ------
    TypeError
        `ocp` is no OCP; `max_iter` is no integer; `real_time` or `jit` is no bool.
    ValueError
        `sampling_time` or `max_time` is not a finite number > 0, `max_iter` < 1, or
        `budget_tol` is not a finite number >= 0.
    """
    from ..ocp.problem import OCP

    if not isinstance(ocp, OCP):
        raise TypeError(f"`ocp` must be an ocpkit OCP, got {type(ocp).__name__}")
    if sampling_time is not None:
        check_positive(sampling_time, "sampling_time")
    if max_iter is not None:
        check_int(max_iter, "max_iter", 1)
    if max_time is not None:
        check_positive(max_time, "max_time")
    check_bool(real_time, "real_time")
    check_positive(budget_tol, "budget_tol", strict=False)
    check_bool(jit, "jit")


def check_within_horizon(sampling_time: float, horizon: Any) -> None:
    """`sampling_time` must not pass a fixed horizon: a plan covers ``[t, t + tf]`` only,
    and holding its first control past that drives the state anywhere."""
    if not horizon.free and float(sampling_time) > float(horizon.tf) * (1 + 1e-12):
        raise ValueError(
            f"`sampling_time` must be <= the horizon tf = {float(horizon.tf):g} s (a plan "
            f"covers one horizon), got {float(sampling_time):g} s")


def check_unchanged(ocp: Any, version: int) -> None:
    """Refuse a re-plan of an OCP that changed (a constraint, a cost, a bound) after the
    MPC built its NLP: the NLP would silently ignore the change."""
    if ocp._version != version:
        raise OCPDefinitionError(
            "`ocp` changed after the MPC was made (a constraint, cost, bound or state was "
            "added or set): the MPC's NLP does not have it; make a new MPC from the OCP "
            "(`MPC.set_parameter` changes parameters without a rebuild)")


def _budget_options(plugin: str, max_iter: int | None, max_time: float | None) -> dict:
    out: dict[str, Any] = {}
    if max_iter is not None:
        if plugin == "sqpmethod":
            out["max_iter"] = max_iter
        else:
            out[plugin] = {"max_iter": max_iter}
    if max_time is not None:
        if plugin != "ipopt":
            raise OptionError(f"`max_time` needs solver='ipopt' (IPOPT's max_wall_time); "
                              f"{plugin} has no time limit: use `max_iter`")
        out.setdefault("ipopt", {})["max_wall_time"] = max_time
    return out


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
    """A second instance of `nlp`'s solver for warm re-plans: warm-start settings under the
    user's options, the budget over them (IPOPT reuses the first instance's derivatives)."""
    plugin = nlp.preset.plugin
    warm = {plugin: {**WARM_OPTIONS.get(plugin, {}), **MPC_WARM_OPTIONS.get(plugin, {})}}
    if plugin == "ipopt":
        tol = float(nlp.options.get("ipopt", {}).get("tol", 1e-8))
        warm[plugin]["mu_init"] = IPOPT_WARM_MU_PER_TOL * tol
    opts = _merge(warm if warm[plugin] else {}, nlp.options)
    opts = _merge(opts, _budget_options(plugin, max_iter, max_time))
    if plugin == "ipopt":
        opts.update(_derivative_options(nlp.solver))
    return ca.nlpsol(nlp.solver.name() + "_mpc", plugin, nlp.source, opts)


def finite_result(res: dict) -> bool:
    """Whether a solver result's iterate, cost and constraints are finite, fatrop's NaN-safe
    cost sentinel (`ocpkit.ocp.solvers.sanitize`) counting as NaN."""
    return all(all_finite(res[k]) for k in ("x", "f", "g"))


def worst_violation(res: dict, bounds: tuple) -> float:
    """Largest violation of a bound or constraint at the solver's returned point."""
    lbx, ubx, lbg, ubg = bounds
    w, g = res["x"], res["g"]
    return max(float(np.maximum(lbx - w, w - ubx).max(initial=0.0)),
               float(np.maximum(lbg - g, g - ubg).max(initial=0.0)))


class MeasuredBounds:
    """The solver's ``lbx, ubx, lbg, ubg`` of an MPC re-plan from the measured state.

    The OCP's own numbers (state and control bounds, the horizon's, final states) are
    assembled by `assemble` (``NLP.maps.bounds``) again only when they changed since the last
    call; node 0's states are left free and fixed by their initial rows to the measurement.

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
        ocp = self.ocp
        key = (ocp._x_lb.tobytes(), ocp._x_ub.tobytes(), ocp._u_lb.tobytes(),
               ocp._u_ub.tobytes(), ocp.horizon.lower, ocp.horizon.upper,
               tuple(ocp._final.items()))
        if self._cache is None or self._cache[0] != key:
            lbx, ubx, lbg, ubg = self.assemble(
                (ocp._x_lb, ocp._x_ub), (ocp._u_lb, ocp._u_ub),
                (ocp.horizon.lower, ocp.horizon.upper),
                dict.fromkeys(range(ocp.model.nx), 0.0), ocp._final,
                v_bounds=ocp._terms.variable_numbers()[1:])
            lbx[self.x0_cols], ubx[self.x0_cols] = -np.inf, np.inf
            self._cache = (key, lbx, ubx, lbg, ubg)
        _, lbx, ubx, lbg, ubg = self._cache
        lbg, ubg = lbg.copy(), ubg.copy()  # each plan keeps its own
        lbg[self.x0_rows], ubg[self.x0_rows] = x[self.x0_idx], x[self.x0_idx]
        return lbx, ubx, lbg, ubg
