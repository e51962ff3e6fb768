"""Measurement of each approach on one problem: build apart from solve, medians of repeats.

A :class:`Measurement` is one row of a benchmark table. Definitions, the same for every
baseline built on casadi (plain Opti, Opti + fatrop, rockit):

- ``first``: wall time of constructing the problem plus its first solve;
- ``solve``: median wall time of re-solving the built problem from the same stored guess;
- ``build``: ``first - solve``, i.e. everything the first solve costs beyond a re-solve
  (problem construction, transcription, solver and function construction).

For ocpkit, ``build`` is the first solve's ``sol.stats.build_time`` (ocpkit times its own
build), ``first`` the wall time of ``OCP`` construction plus the first ``ocp.solve``, and
``warm`` the median of re-solves after a parameter change with the previous solution as
guess. SLSQP has no build step. The ocpkit problems are the DESIGN.md formulation of P1 and
the spec's P3 plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any, Callable

import _baselines as B
import _timing as T
import casadi as ca

__all__ = ["Measurement", "measure_slsqp", "measure_baseline", "measure_opti_function",
           "measure_ocpkit", "ocpkit_problem", "ocpkit_transcription", "ocpkit_available",
           "table", "warm_up", "attempt"]


@dataclass
class Measurement:
    """One approach on one problem. Times in seconds; None where not measured."""

    name: str
    problem: str
    build: float | None
    first: float | None
    solve: float | None
    warm: float | None
    iterations: int | None
    tf: float
    cost: float
    success: bool
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN costs become None)."""
        out = asdict(self)
        return {k: (None if isinstance(v, float) and math.isnan(v) else v)
                for k, v in out.items()}


def warm_up() -> None:
    """Load the IPOPT and fatrop plugins once, so the first row measured is not charged."""
    x = ca.SX.sym("x")
    options = {"ipopt": {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}},
               "fatrop": {"print_time": False, "structure_detection": "none",
                          "fatrop": {"print_level": 0}}}
    for plugin, opts in options.items():
        if ca.has_nlpsol(plugin):
            ca.nlpsol("warm_up", plugin, {"x": x, "f": (x - 1) ** 2}, opts)(x0=0)


def attempt(measure: Callable[[], Measurement]) -> Measurement | str:
    """Run ``measure``; a failure of the code under test is reported, not raised."""
    try:
        return measure()
    except Exception as err:  # noqa: BLE001 - any failure of a measured library is data here
        text = " | ".join(line.strip() for line in str(err).strip().splitlines())
        return f"{type(err).__name__}: {text[:300]}"


def _row(name: str, problem: B.Problem, build: float | None, first: float | None,
         times: list[float], result: Any, warm: float | None = None,
         note: str = "") -> Measurement:
    return Measurement(name, problem.name, build, first, T.median(times), warm,
                       result.iterations, float(result.tf), float(result.cost),
                       bool(result.success), note)


def measure_slsqp(problem: B.Problem, N: int, repeats: int) -> Measurement:
    """The homework's SLSQP, solved ``repeats`` times (it has no build step)."""
    times, result = T.repeat(lambda: B.solve_slsqp(problem, N), repeats)
    return _row("scipy SLSQP (finite differences)", problem, None, None, times, result,
                note="tf >= 1")


def measure_baseline(name: str, make: Callable[[], Any], problem: B.Problem,
                     repeats: int) -> Measurement:
    """A casadi baseline: construct + first solve, then ``repeats`` re-solves.

    Only the solver call is timed (``solve_raw``); turning its solution into arrays is not
    (for rockit, ``sample`` adds about 30 ms a call).
    """
    start = time.perf_counter()
    baseline = make()
    baseline.solve_raw()
    first = time.perf_counter() - start
    times, raw = T.repeat(baseline.solve_raw, repeats)
    result = baseline.extract(raw)
    return _row(name, problem, max(first - T.median(times), 0.0), first, times, result)


def measure_opti_function(problem: B.Problem, N: int, repeats: int) -> Measurement:
    """Plain Opti (expand) called through ``opti.to_function``."""
    start = time.perf_counter()
    baseline = B.OptiIpopt(problem, N, expand=True)
    baseline.make_function()
    baseline.solve_function()
    first = time.perf_counter() - start
    times, result = T.repeat(baseline.solve_function, repeats)
    check = baseline.solve()  # to_function gives no stats: take them from opti.solve()
    result = B.Result(result.tf, result.cost, result.x, result.u, check.success,
                      check.iterations)
    return _row("plain Opti + IPOPT, to_function", problem, max(first - T.median(times), 0.0),
                first, times, result)


# --------------------------------------------------------------------------- ocpkit
def ocpkit_available() -> str | None:
    """None when ``ocpkit.ocp`` offers the OCP API, else the reason it does not."""
    try:
        from ocpkit.ocp import OCP, FreeTime, MultipleShooting  # noqa: F401
    except ImportError as err:
        return f"ocpkit.ocp not importable yet ({err})"
    return None


def ocpkit_problem(problem: B.Problem, param: float | None = None) -> tuple[Any, str, Any]:
    """The ocpkit OCP of ``P1`` or ``P3``, the name of its parameter, and its guess.

    Both come from `ocpkit.bench.reference` (P1 as DESIGN.md writes it); P1 starts from
    ocpkit's default guess, P3 from `p3_guess`, which reaches the spec's optimum.
    """
    from ocpkit.bench.reference import p1_ocp, p3_guess, p3_ocp

    value = problem.param if param is None else param
    if problem is B.P1:
        return p1_ocp(value), "alpha", None
    if problem is B.P3:
        return p3_ocp(weight=value), "weight", p3_guess()
    raise ValueError(f"`problem` must be P1 or P3, got {problem.name!r}")


def ocpkit_transcription(kind: str, N: int) -> Any:
    """``MultipleShooting(N, "euler")`` or ``DirectCollocation(N)`` (if ocpkit has it)."""
    import ocpkit.ocp as oo

    if kind == "ms":
        return oo.MultipleShooting(N=N, integrator="euler")
    if kind == "dc":
        if not hasattr(oo, "DirectCollocation"):
            raise ImportError("ocpkit.ocp has no DirectCollocation yet")
        return oo.DirectCollocation(N=N)
    raise ValueError(f"`kind` must be 'ms' or 'dc', got {kind!r}")


def measure_ocpkit(problem: B.Problem, N: int, repeats: int, solver: str = "ipopt",
                   warm_param: float | None = None, kind: str = "ms") -> Measurement:
    """ocpkit: first solve (build), cold re-solves from the default guess, warm re-solves.

    The warm re-solve sets the parameter to ``warm_param`` (default: 1.2 x the problem's) and
    passes the cold solution as ``guess``; the parameter is restored afterwards.
    """
    start = time.perf_counter()
    ocp, pname, guess = ocpkit_problem(problem)
    tr = ocpkit_transcription(kind, N)
    sol = ocp.solve(tr, solver=solver, guess=guess)
    first = time.perf_counter() - start
    build = sol.stats.build_time
    times, sol = T.repeat(lambda: ocp.solve(tr, solver=solver, guess=guess), repeats)
    new_value = 1.2 * problem.param if warm_param is None else warm_param
    ocp.set_parameter(pname, new_value)
    warm_times, warm_sol = T.repeat(lambda: ocp.solve(tr, solver=solver, guess=sol), repeats)
    ocp.set_parameter(pname, problem.param)
    result = B.Result(float(sol.tf), float(sol.cost), sol.x, sol.u, bool(sol.success),
                      sol.stats.iterations)
    name = f"ocpkit {type(tr).__name__} + {solver}"
    note = (f"warm: {pname}={new_value:g}, {warm_sol.stats.iterations} it, "
            f"success={warm_sol.success}")
    return _row(name, problem, build, first, times, result, T.median(warm_times), note)


def table(rows: list[Measurement], reference: Measurement | None) -> str:
    """The benchmark table, ratios (row / reference) for build and solve."""
    headers = ["approach", "build", "first", "solve", "solve ratio", "build ratio", "warm", "it",
               "tf", "cost", "ok", "note"]
    body = []
    for r in rows:
        body.append([
            r.name, T.fmt_time(r.build), T.fmt_time(r.first), T.fmt_time(r.solve),
            T.ratio(r.solve, reference.solve if reference else None),
            T.ratio(r.build, reference.build if reference else None),
            T.fmt_time(r.warm), "—" if r.iterations is None else r.iterations,
            f"{r.tf:.4f}", f"{r.cost:.5f}", "yes" if r.success else "NO", r.note,
        ])
    return T.format_table(headers, body)
