"""``solver="auto"`` around a solve: the problem's structure, the pick, and the fallback.

`structure` reads what the rule of `ocpkit.ocp.solvers.auto` needs from a statement and a
transcription; `resolve` turns ``"auto"`` into the `Choice` (kept per statement version,
transcription and options, so that a re-solve does not decide again); `with_fallback`
runs a solve with the picked solver and, when it ends with a failure or a spent budget or
the solver cannot take the problem (`CANNOT`: an `OCPDefinitionError`, `OptionError` or
CasADi's `RuntimeError` of its build), solves again with the fallback solver from the
same start; `solve_auto` and `build_auto` then keep the fallback as the choice, so that
re-solves do not try the pick again. The returned
solution's ``stats.solver`` names the solver that produced it and ``stats.solver_choice``
says why, the fallback included.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from ...errors import OCPDefinitionError, OptionError
from ..solvers.auto import FALLBACK, Choice, Structure, choose, is_auto
from ..solvers.base import Solver
from ..solvers.registry import SOLVERS
from ..statement.view import StatementView
from ..transcriptions.base import Transcription

__all__ = ["REQUESTED", "CANNOT", "structure", "phases_structure", "resolve", "solve_auto",
           "build_auto", "demoted", "with_fallback", "pick", "budget_needs", "is_auto"]

#: `SolveStats.solver_choice` of a solve whose solver the user named.
REQUESTED = "requested"

S = TypeVar("S")

#: What a solver that cannot take a problem raises at its build: ocpkit's own checks, or
#: CasADi's (fatrop's structure detection rejects some collocation layouts).
CANNOT = (OCPDefinitionError, OptionError, RuntimeError)


def structure(statement: StatementView, transcription: Transcription,
              needs: tuple[str, ...] = (), replans: bool = False) -> Structure:
    """The `Structure` of `statement` under `transcription` (one phase; `replans`: solved
    again and again from the last plan, as an MPC does).
    """
    return Structure(stagewise_capable=bool(transcription.stagewise_capable),
                     free_time=bool(statement.horizon.free), N=int(transcription.N),
                     needs=tuple(needs), replans=bool(replans),
                     dae=bool(getattr(statement.model, "nz", 0)))


def phases_structure(statements: list[StatementView],
                     transcriptions: list[Transcription]) -> Structure:
    """The `Structure` of a multi-phase trajectory: its phases' statements and
    transcriptions together (stage-wise if every phase is, free time if any phase has it).
    """
    return Structure(stagewise_capable=all(bool(t.stagewise_capable) for t in transcriptions),
                     free_time=any(bool(s.horizon.free) for s in statements),
                     dae=any(bool(getattr(s.model, "nz", 0)) for s in statements),
                     N=sum(int(t.N) for t in transcriptions), phases=len(transcriptions))


def _key(statement: StatementView, transcription: Transcription,
         solver_options: Mapping[str, Any] | None, needs: tuple[str, ...]) -> tuple | None:
    if not isinstance(transcription, Transcription):
        return None
    key = (statement.version, transcription.key(), repr(solver_options), needs)
    try:
        hash(key)
    except TypeError:
        return None
    return key


def resolve(statement: StatementView, cache: dict | None, transcription: Transcription,
            solver_options: Mapping[str, Any] | None,
            needs: tuple[str, ...] = ()) -> Choice:
    """The automatic `Choice` for `statement` under `transcription`, kept in `cache` (a
    dict, or None to decide afresh) per statement version, transcription and options.
    Something other than a `Transcription` gets the fallback, whose build names the error.
    """
    if not isinstance(transcription, Transcription):
        return Choice(SOLVERS[FALLBACK], f"auto: -> {FALLBACK}", None)
    key = None if cache is None else _key(statement, transcription, solver_options, needs)
    if key is not None and cache is not None:
        hit = cache.get(key)
        if hit is not None:
            return hit
    choice = choose(structure(statement, transcription, needs), solver_options)
    if key is not None and cache is not None:
        cache[key] = choice
    return choice


def demoted(choice: Choice, why: str) -> Choice:
    """`choice` after its solver could not take the problem: the fallback, for good."""
    assert choice.fallback is not None
    return Choice(choice.fallback, f"{choice.reason}; {why}; fell back to "
                                   f"{choice.fallback.name}", None)


def solve_auto(statement: StatementView, cache: dict, transcription: Transcription,
               solver_options: Mapping[str, Any] | None, solve: Callable[[Solver], S]) -> S:
    """`with_fallback` on the kept `resolve` choice; a pick that cannot take the problem
    (its build raised) is replaced by the fallback in `cache`, so that re-solves do not
    try it again.
    """
    choice = resolve(statement, cache, transcription, solver_options)

    def demote(why: str) -> None:  # rare: the key is made only then
        key = _key(statement, transcription, solver_options, ())
        if key is not None:
            cache[key] = demoted(choice, why)

    return with_fallback(solve, choice, demote)


def build_auto(statement: StatementView, cache: dict, transcription: Transcription,
               solver_options: Mapping[str, Any] | None, build: Callable[[Solver], S]) -> S:
    """``build(pick)``, or ``build(fallback)`` when the pick cannot take the problem (kept
    in `cache` as for `solve_auto`).
    """
    choice = resolve(statement, cache, transcription, solver_options)
    try:
        return build(choice.solver)
    except CANNOT as exc:
        if choice.fallback is None:
            raise
        key = _key(statement, transcription, solver_options, ())
        fixed = demoted(choice, _cannot(choice.solver, exc))
        if key is not None:
            cache[key] = fixed
        return build(fixed.solver)


def _cannot(solver: Solver, exc: BaseException) -> str:
    return (f"{solver.name} cannot take it ({type(exc).__name__}: "
            f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''})")


def budget_needs(real_time: bool = False, max_iter: int | None = None,
                 max_time: float | None = None) -> tuple[str, ...]:
    """The `Solver` fields a controller's settings need: real-time iterations, an
    iteration budget, a wall-time budget.
    """
    wanted = (("real_time", real_time), ("iteration_option", max_iter is not None),
              ("time_option", max_time is not None))
    return tuple(name for name, on in wanted if on)


def pick(statement: StatementView, transcription: Any, solver: str | Solver,
         solver_options: Mapping[str, Any] | None, needs: tuple[str, ...] = (),
         replans: bool = False) -> tuple[str | Solver, str]:
    """``(solver, why)``: `solver` as given with `REQUESTED`, or for ``"auto"`` the pick of
    the rule for `statement` under `transcription` (no fallback: for a caller that runs
    one solver throughout, a code export say) and its reason. A `transcription` that is not one
    gets the fallback solver, so that the caller's own check names the problem.
    """
    if not is_auto(solver):
        return solver, REQUESTED
    if not isinstance(transcription, Transcription):
        return FALLBACK, f"auto: -> {FALLBACK}"
    choice = choose(structure(statement, transcription, needs, replans), solver_options)
    return choice.solver, choice.reason


def _status(sol: Any) -> str:
    return str(getattr(sol, "status", "unknown"))


def with_fallback(solve: Callable[[Solver], S], choice: Choice,
                  demote: Callable[[str], None] | None = None) -> S:
    """``solve(choice.solver)``, solved again by ``choice.fallback`` if that fails.

    Parameters
    ----------
    solve : callable
        ``solve(solver) -> solution``: one solve from the caller's start (its guess), a
        solution with ``success``, ``status`` and ``stats`` (``solver``, ``solver_choice``).
    choice : Choice
        From `resolve` or `ocpkit.ocp.solvers.auto.choose`.
    demote : callable, optional
        ``demote(why)``, called when the pick raised (`CANNOT`: it cannot take the
        problem), so that the caller stops trying it.

    Returns
    -------
    solution
        The picked solver's if it succeeded (or no fallback is set), else the fallback's;
        ``stats.solver_choice`` set to the reason.
    """
    first = choice.solver
    try:
        sol = solve(first)
    except CANNOT as exc:
        if choice.fallback is None:
            raise
        why = _cannot(first, exc)
        if demote is not None:
            demote(why)
    else:
        if bool(getattr(sol, "success", False)) or choice.fallback is None:
            sol.stats.solver_choice = choice.reason  # type: ignore[attr-defined]
            return sol
        why = f"{first.name} failed (status {_status(sol)})"
    fallback = choice.fallback
    sol = solve(fallback)
    sol.stats.solver_choice = (  # type: ignore[attr-defined]
        f"{choice.reason}; {why}; fell back to {fallback.name}")
    return sol
