"""What an `MPC` under ``solver="auto"`` does with a re-plan its solver failed.

The rule's pick for re-plans (`ocpkit.ocp.solvers.auto`, the ``"re-plans"`` row) is kept for
every re-plan; a re-plan it fails (a failure status, a NaN or inf, an exception, the
watchdog, or a spent budget whose iterate is not feasible) is solved again within the same
step by the rule's fallback solver (IPOPT): on the MPC's own NLP (the same variables in the
same order, so the plan reads back as any other), from the same start point (the shifted
plan with the measured state; no multipliers: the failed solver's may be what went wrong),
with that solver's own settings, the user's options and the MPC's iteration and time
budgets. Its result is judged by the same rule (`judge`); if it succeeds it is applied, and
the step's ``stats.solver`` names the fallback and ``stats.solver_choice`` says what
happened (``"...; fatrop failed (status ...); fell back to ipopt"``). If it fails too, the
MPC's `on_failure` applies as without a fallback, the failure recording both statuses. The
next re-plan tries the pick again, warm-started from the fallback's plan: one hard step does
not say the problem is not the pick's. No fallback runs where the user named the solver, in
real-time iterations, or when the user's options are the pick's own (the fallback would
reject them).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .._casadi.fastcall import PinnedCall
from ..ocp.nlp.built import NLP
from ..ocp.session.auto import CANNOT, REQUESTED, structure
from ..ocp.solvers.auto import FALLBACK, choose, is_auto
from ..ocp.solvers.base import Solver
from ..ocp.solvers.quiet import build_nlpsol
from ..ocp.solvers.registry import budget_options, merge_options, resolve_options
from ..ocp.solvers.scaling import solver_problem, wrap_call
from ..ocp.solvers.status import UNKNOWN_STATUSES, named_status
from ..ocp.solvers.watchdog import WATCHDOG_STATUS, SolverHang
from ..ocp.transcriptions.base import Transcription
from .mpc_setup import finite_result, worst_violation

__all__ = ["Verdict", "judge", "replan_choice", "build_replans", "ReplanFallback", "called",
           "LIMIT_STATUS"]

#: What `judge` names a catch-all status at the iteration budget (as `named_status` does).
LIMIT_STATUS = "Maximum_Iterations_Exceeded"


@dataclass(frozen=True)
class Verdict:
    """What a re-plan's result is worth.

    Attributes
    ----------
    status : str
        The solver's status (``"non-finite"`` for a NaN or inf in a result that raised
        nothing).
    finite : bool
        The iterate, cost and constraints are finite.
    worst : float
        Largest violation of a bound or constraint at the returned point (NaN when not
        finite).
    converged : bool
        The solver reported success, on a finite result, without an error.
    limited : bool
        Stopped by the budget on a warm re-plan with a feasible iterate (within
        ``budget_tol``; any iterate in real-time mode): applied.
    """

    status: str
    finite: bool
    worst: float
    converged: bool
    limited: bool

    @property
    def ok(self) -> bool:
        """Whether the re-plan is applied."""
        return self.converged or self.limited


def judge(preset: Solver, res: dict | None, stats: Mapping[str, Any], error: str | None,
          bounds: tuple, budgeted: bool, real_time: bool, budget_tol: float,
          max_iter: int | None = None) -> Verdict:
    """The `Verdict` on one solver call of a re-plan.

    A catch-all status (fatrop's ``SOLVER_RET_UNKNOWN``) is named from the returned iterate
    (`ocpkit.ocp.solvers.status.named_status`): at `max_iter` iterations of a budgeted
    call it is the budget's (``Maximum_Iterations_Exceeded``, applied under the same rule as
    any spent budget), else ``Infeasible_Point`` or ``Numerical_Difficulties``.

    Parameters
    ----------
    preset : Solver
        The solver that ran (its statuses).
    res : dict or None
        Its outputs (None when it raised).
    stats : mapping
        Its statistics.
    error : str or None
        The message of what it raised (`called`).
    bounds : tuple of ndarray
        ``(lbx, ubx, lbg, ubg)`` of the re-plan.
    budgeted : bool
        The call ran under the MPC's budget (a warm re-plan, or the fallback).
    real_time : bool
        Real-time iterations: every finite iterate of a spent budget is applied.
    budget_tol : float
        The largest violation of an applied budget-limited iterate.
    max_iter : int, optional
        The MPC's iteration budget of a budgeted call.
    """
    status = preset.status(stats, "exception" if error else "unknown")
    # A NaN or inf anywhere (fatrop's NaN-safe cost sentinel included) is never success.
    finite = res is not None and finite_result(res)
    worst = worst_violation(res, bounds) if res is not None and finite else float("nan")
    converged = finite and error is None and bool(stats.get("success", False))
    spent = preset.is_limited(stats)
    if finite and error is None and not converged and status in UNKNOWN_STATUSES:
        budget = {preset.plugin: {"max_iter": max_iter}} if budgeted and max_iter else {}
        status = named_status(status, preset.plugin, budget, int(stats.get("iter_count", 0)),
                              worst, budget_tol)
        spent = spent or status == LIMIT_STATUS
    limited = (finite and error is None and not converged and budgeted and spent
               and (real_time or worst <= budget_tol))
    if not finite and error is None:
        status = "non-finite"
    return Verdict(status, bool(finite), worst, bool(converged), bool(limited))


def called(caller: Any, inputs: dict) -> tuple[dict | None, dict, str | None, float]:
    """``caller(inputs)`` as ``(outputs or None, stats, error message or None, seconds)``: a
    re-plan stopped by the watchdog or raising is a named failure, not an exception.
    """
    error, res, stats = None, None, {}
    t0 = time.perf_counter()
    try:
        res, stats = caller(inputs)
    except SolverHang as exc:  # stopped by the watchdog: a named failure, not a hang
        error, stats = str(exc), {"return_status": WATCHDOG_STATUS}
    except RuntimeError as exc:
        error = str(exc).strip().splitlines()[-1] if str(exc).strip() else "error"
    return res, stats, error, time.perf_counter() - t0


def replan_choice(statement: Any, transcription: Any, solver: str | Solver,
                  solver_options: Mapping[str, Any] | None, needs: tuple[str, ...]
                  ) -> tuple[str | Solver, str, Solver | None]:
    """``(solver, why, fallback)`` of an `MPC`: `solver` as given with
    `ocpkit.ocp.session.auto.REQUESTED` and no fallback, or for ``"auto"`` the rule's pick
    for re-plans, its reason and the solver that solves again a re-plan it fails (None
    when the pick is that solver, or the options are the pick's own). Something other than
    a `Transcription` gets the fallback solver alone, so that the caller's own check names
    the problem.
    """
    if not is_auto(solver):
        return solver, REQUESTED, None
    if not isinstance(transcription, Transcription):
        return FALLBACK, f"auto: -> {FALLBACK}", None
    choice = choose(structure(statement, transcription, needs, True), solver_options)
    return choice.solver, choice.reason, choice.fallback


def build_replans(build: Callable[[str | Solver], NLP], solver: str | Solver, reason: str,
                  fallback: Solver | None) -> tuple[NLP, str, Solver | None]:
    """``(build(solver), reason, fallback)``, or, when the pick cannot take the problem (its
    build raised one of `ocpkit.ocp.session.auto.CANNOT`: fatrop refusing a stage structure,
    say) and there is a fallback, ``(build(fallback), reason saying so, None)``: the MPC then
    runs the fallback throughout. Without a fallback the error is raised.
    """
    try:
        return build(solver), reason, fallback
    except CANNOT as exc:
        if fallback is None:
            raise
        said = str(exc).strip().splitlines()
        name = solver.name if isinstance(solver, Solver) else str(solver)
        why = (f"{reason}; {name} cannot take it ({type(exc).__name__}: "
               f"{said[0] if said else ''}); fell back to {fallback.name}")
        return build(fallback), why, None


class ReplanFallback:
    """The fallback solver on an MPC's NLP, built at its first use.

    Parameters
    ----------
    nlp : NLP
        The MPC's built NLP (its expressions: `NLP.w`, `NLP.f`, `NLP.g`, `NLP.p`, as stated,
        without the picked solver's NaN-safe or scaled cost).
    solver : Solver
        The fallback (`ocpkit.ocp.solvers.auto.FALLBACK`'s `Solver`).
    solver_options : mapping or None
        The user's options (the fallback accepts them: `choose` checked).
    max_iter, max_time : int or float or None
        The MPC's budgets of a re-plan.
    reason : str
        The pick's reason line (`MPC.solver_choice`).
    """

    def __init__(self, nlp: NLP, solver: Solver, solver_options: Mapping[str, Any] | None,
                 max_iter: int | None, max_time: float | None, reason: str) -> None:
        self.nlp, self.solver, self.reason = nlp, solver, reason
        suggested = (nlp.transcription.solver_defaults(solver)
                     if isinstance(nlp.transcription, Transcription) else None)
        self._options = merge_options(resolve_options(solver, solver_options, suggested),
                                      budget_options(solver, max_iter, max_time))
        self._call: Any = None

    def _caller(self) -> Any:
        if self._call is None:  # the problem as the fallback takes it (IPOPT: as stated)
            nlp = self.nlp
            problem, scaling = solver_problem(nlp.w, nlp.f, nlp.g, nlp.p, self.solver)
            fn: ca.Function = build_nlpsol(f"{nlp.solver.name()}_fallback", self.solver,
                                           problem, self._options)
            self._call = wrap_call(PinnedCall(fn), scaling)
        return self._call

    def solve(self, inputs: Mapping[str, np.ndarray]
              ) -> tuple[dict | None, dict, str | None, float]:
        """The fallback's solve from ``inputs["x0"]`` (multipliers left out): as `called`."""
        start = {k: v for k, v in inputs.items() if k not in ("lam_x0", "lam_g0")}
        return called(self._caller(), start)

    def why(self, failed: str, status: str) -> str:
        """The step's ``solver_choice`` after `failed` ended with `status`."""
        return f"{self.reason}; {failed} failed (status {status}); fell back to " \
               f"{self.solver.name}"

    def retry(self, inputs: Mapping[str, np.ndarray], bounds: tuple, failed: str,
              verdict: Verdict, error: str | None, budget_tol: float,
              max_iter: int | None) -> tuple[dict | None, dict, str | None, float, Verdict, str]:
        """A re-plan that `failed` (a solver's name) ended with `verdict` (and `error`),
        solved again by the fallback from the same start: ``(outputs, stats, error,
        seconds, its verdict, the step's solver_choice)``. When the fallback fails too, the
        error names both solvers.
        """
        first = error or f"{failed}: {verdict.status}"
        res, stats, error, seconds = self.solve(inputs)
        again = judge(self.solver, res, stats, error, bounds, True, False, budget_tol,
                      max_iter)
        if not again.ok:
            error = f"{first}; {error or f'{self.solver.name}: {again.status}'}"
        return res, stats, error, seconds, again, self.why(failed, verdict.status)
