"""``solver="auto"``: which registered solver to try first for a problem, and why.

The rule is a table of data, `RULES`: a problem class (from the problem's `Structure`)
to the solver names to try, in order. The first one that CasADi has, that has every
field the caller needs (`Structure.needs`: a wall-time budget, real-time iterations, code
generation) and that accepts the user's ``solver_options`` is picked; a candidate that
rejects the options (a bare IPOPT option name, ``"ipopt.tol"``) is passed over. A solve
that the picked solver ends with a failure or a spent budget is solved again by
`FALLBACK` from the same start (`ocpkit.ocp.session.auto`). Adding a solver to the rule
is one name in one row of `RULES`.

Why the table is what it is (measured on the bench library, ``ocpkit.bench.problems()``,
each problem under ms-euler, ms-rk4, ss-rk4 and dc-radau3 at N = 50, both solvers from the
same default start; ``benchmarks/default_path.py`` repeats the comparison):

- Free final time: IPOPT (``benchmarks/free_time.py``: every free-time library problem
  and the users' P1 and minimum-time car, under ms-euler, ms-rk4 and dc-radau3 at N = 30,
  50 and 100, 72 cases, each solver from the same default start). Against IPOPT's optimum
  (the same to 1e-6 relative) fatrop with ocpkit's defaults ends at the same one in 59
  cases, a better one in 5, a worse one in 6 and fails in 2 (IPOPT solves again); with a
  smaller initial barrier parameter (``fatrop.mu_init`` 1e-2; fatrop's default, like
  IPOPT's, is 0.1) 61 / 6 / 4 / 1, with 1e-3 60 / 6 / 4 / 2. The optima that differ are
  the P3 plan's (within about 1 % of each other) and P1's with alpha 0.1 (within 3e-4):
  which one a path ends in is luck, IPOPT's as much as fatrop's, and on the aggregate
  fatrop would win, its re-solves at 0.51-0.59x IPOPT's (geometric mean, a fallback's try
  included; its first solve at 1.7-1.9x). It is not picked because this rule is held
  to never ending worse than IPOPT on the library under ms-rk4 and dc-radau3 at N = 50,
  and every variant does there: the P3 plan with dc-radau3 at 11.2779 against 11.2634,
  with ocpkit's defaults also with ms-rk4 (11.2903 against 11.2412), with mu_init 1e-2
  also P1 (alpha 0.1) with dc-radau3 (5.001981 against 5.001910). That P3 loss is the
  layout's, not fatrop's iterations: IPOPT itself, on the NLP laid out as fatrop is given
  it (the final time a state at every stage), ends at the same 11.2779, and over the 72
  cases at the same optimum as on its own layout in 62, better in 5, worse in 5 (all
  worse ones the P3 plan's). On P1 with alpha 1 and 10, the double integrator, the
  brachistochrone and the car every variant reaches IPOPT's optimum (or fails over to it).
- Not stage-wise (single shooting has no states as variables): IPOPT, the only one that
  takes it.
- Phases: fatrop, then IPOPT. The two-phase brachistochrone: the same optimum (to 1.2e-8)
  in 22-46 iterations against IPOPT's 32-60, 1.2-2.3x faster.
- MPC re-plans (a fixed-time, ODE problem of at most `LARGE_N` intervals, solved again and
  again from the last plan; a free-time, DAE or large MPC is classed as its problem):
  fatrop, then IPOPT. ``benchmarks/mpc_auto.py --repeats 5 --no-compile`` (one closed
  loop of each solver in turn, interpreted functions, 100 re-plans a loop, the 2-core
  machine at a load of about 2.5): P3 in the wind (N = 20), median step 3.4-3.7 ms with
  fatrop against 5.9 ms with IPOPT (95th percentile 8.2-10.3 against 16.5 ms; a plain
  Opti loop 9.6 ms); a unicycle around a disc (N = 20), 2.2-2.4 against 3.8 ms (Opti
  11.0 ms). Both with 0 failed steps and the same closed loop (P3: final error 0.162,
  closest approach 3.092 m). The older measurement here (fatrop 7.0 against IPOPT 3.4 ms)
  predates fatrop's long-lived watched worker, its stage structure and its re-plan
  settings (`ocpkit.ocp.solvers.fatrop`). A re-plan fatrop fails is solved again by IPOPT
  from the same start within that step (`ocpkit.controllers.mpc_fallback`). With
  real-time iterations or a budget the caller needs, the solver that has them (a
  wall-time budget: IPOPT).
- DAE: IPOPT. dae-index1 (MS RK4, N = 50): fatrop 24 ms a re-solve against 4.7 ms for
  IPOPT (Opti) on the same NLP, the same 4 iterations and optimum
  (``benchmarks/default_path.py``).
- Large (more than `LARGE_N` intervals): IPOPT. fatrop's cost per iteration grows as
  N^1.30 against IPOPT's N^0.90 (P1 at N = 1600: 407 ms against 323 ms a solve).
- Fixed-time, stage-wise (design variables, integrals and boundary relations included):
  fatrop, then IPOPT. Every such library problem (block-move, bryson-denham,
  hypersensitive, isoperimetric, hull, lq-smooth) reached IPOPT's optimum to 1e-9
  relative with fatrop. Re-solves, fatrop (its calls in one long-lived watched child)
  against ocpkit's IPOPT in the same run (``benchmarks/default_path.py --repeats 7``,
  load about 1): bryson-denham 4.2 against 7.3 ms, a pendulum swing-up 9.1 against
  24.8 ms, isoperimetric 3.8 against 4.6 ms, the one-iteration LQ problems (block-move,
  hull, lq-smooth, hypersensitive) even at 2.4-2.8 ms; a state-constrained oscillator
  loses, 34.9 against 16.6 ms (fatrop 37 iterations, IPOPT 16, the same optimum). On a
  loaded machine the round trip to the watched child waits for the scheduler and the
  one-iteration problems lose 2-5x. fatrop's first solve (its build) costs about twice
  IPOPT's (block-move 77 against 37 ms). A fatrop failure (a pendulum swing-up with too
  little torque: Infeasible_Point) is solved again by IPOPT.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ...errors import OptionError
from .base import Solver
from .registry import SOLVERS, resolve_options

__all__ = ["AUTO", "FALLBACK", "LARGE_N", "RULES", "REASONS", "Structure", "Choice",
           "classify", "choose", "is_auto"]

#: The name users pass for the automatic choice.
AUTO = "auto"

#: The solver that solves again what the picked one could not.
FALLBACK = "ipopt"

#: Above this many intervals a stage-wise problem counts as large (see the docstring).
LARGE_N = 400

#: Problem class -> registered solver names to try, in order (see the module docstring).
RULES: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "not stage-wise": ("ipopt",),
    "phases": ("fatrop", "ipopt"),
    "re-plans": ("fatrop", "ipopt"),
    "free time": ("ipopt",),
    "DAE": ("ipopt",),
    "large": ("ipopt",),
    "stage-wise": ("fatrop", "ipopt"),
})

#: Problem class -> what the reason line says about it.
REASONS: Mapping[str, str] = MappingProxyType({
    "not stage-wise": "the transcription has no stage-wise NLP",
    "phases": "a multi-phase trajectory",
    "re-plans": "re-plans from the last plan (an MPC)",
    "free time": "a free final time (fatrop ends worse than IPOPT on some, P3 among them)",
    "DAE": "a DAE (algebraic states at every node)",
    "large": f"a stage-wise NLP of more than {LARGE_N} intervals",
    "stage-wise": "a fixed-time stage-wise NLP",
})


@dataclass(frozen=True)
class Structure:
    """What the automatic choice reads of a problem.

    Attributes
    ----------
    stagewise_capable : bool
        The transcription lays states out at every node (not single shooting).
    free_time : bool
        The final time is a decision variable.
    N : int
        Intervals (all phases together).
    phases : int
        Number of phases (1: a single `OCP`).
    replans : bool
        Solved again and again from the last plan (`ocpkit.controllers.MPC`).
    dae : bool
        The model has algebraic states.
    needs : tuple of str
        `Solver` fields the caller needs set (``"time_option"`` for a wall-time budget,
        ``"real_time"``, ``"codegen_options"``, ``"iteration_option"``).
    """

    stagewise_capable: bool = True
    free_time: bool = False
    N: int = 0
    phases: int = 1
    replans: bool = False
    dae: bool = False
    needs: tuple[str, ...] = ()


@dataclass(frozen=True)
class Choice:
    """The outcome of `choose`.

    Attributes
    ----------
    solver : Solver
        The solver to try first.
    reason : str
        One line: the class, the pick and why.
    fallback : Solver or None
        What solves again after a failure of `solver` (None when `solver` is it, or when
        it rejects the user's options: those name `solver`'s own).
    """

    solver: Solver
    reason: str
    fallback: Solver | None


def is_auto(solver: Any) -> bool:
    """Whether `solver` asks for the automatic choice."""
    return isinstance(solver, str) and solver == AUTO


def classify(structure: Structure) -> str:
    """The problem class of `structure`: a key of `RULES`."""
    if not structure.stagewise_capable:
        return "not stage-wise"
    if structure.phases > 1:
        return "phases"
    if structure.replans and not (structure.free_time or structure.dae
                                  or structure.N > LARGE_N):  # else as their class says
        return "re-plans"
    if structure.free_time:
        return "free time"
    if structure.dae:
        return "DAE"
    if structure.N > LARGE_N:
        return "large"
    return "stage-wise"


def _has(solver: Solver, needs: tuple[str, ...]) -> bool:
    return all(getattr(solver, f) is not None and getattr(solver, f) is not False
               for f in needs)


def _accepts(solver: Solver, solver_options: Mapping[str, Any] | None) -> bool:
    if not solver_options:
        return True
    try:
        resolve_options(solver, solver_options)
    except OptionError:
        return False
    return True


def choose(structure: Structure, solver_options: Mapping[str, Any] | None = None) -> Choice:
    """The solver to try first for a problem of `structure`, and why.

    Parameters
    ----------
    structure : Structure
        The problem's structure.
    solver_options : mapping, optional
        The user's options: a candidate that rejects them is passed over.

    Returns
    -------
    Choice

    Raises
    ------
    OptionError
        When no registered solver has what `structure.needs` or takes the options (the
        message of the fallback's own rejection).
    """
    cls = classify(structure)
    names = RULES[cls]
    skipped = []
    for name in names:
        solver = SOLVERS[name]
        if not (solver.available() and _has(solver, structure.needs)
                and _accepts(solver, solver_options)):
            skipped.append(name)
            continue
        fallback: Solver | None = SOLVERS[FALLBACK]
        if fallback is solver or not _accepts(SOLVERS[FALLBACK], solver_options):
            fallback = None  # options for this solver only: no fallback takes them
        why = f"auto: {REASONS[cls]} -> {name}"
        if skipped:
            why += f" ({', '.join(skipped)} passed over: not available, lacking " \
                   f"{', '.join(structure.needs) or 'nothing'} or rejecting the options)"
        return Choice(solver, why, fallback)
    # none fits: another registered solver with the needed fields, else the fallback raises
    for name, solver in SOLVERS.items():
        if name not in names and solver.available() and _has(solver, structure.needs) \
                and _accepts(solver, solver_options):
            return Choice(solver, f"auto: {REASONS[cls]}; only {name} has "
                                  f"{', '.join(structure.needs) or 'the options'}", None)
    fallback = SOLVERS[FALLBACK]
    resolve_options(fallback, solver_options)  # raises the option error, if that is it
    return Choice(fallback, f"auto: {REASONS[cls]} -> {FALLBACK}", None)
