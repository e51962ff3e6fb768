"""The default path (``ocp.solve(tr)``: no solver, no jit argument) against plain
``casadi.Opti`` + IPOPT (``expand=True``) from the same start, in one run.

Problems: every single-phase bench-library problem (``ocpkit.bench.problems()``, MS RK4 at
N = 50, the problem's own guess; the two-phase brachistochrone is skipped: its start
vector is assembled over the phases and Opti would need the junctions stated again) and
the users' problems of ``benchmarks/_users.py`` (not in the library: P1, a minimum-time
car, a pendulum swing-up, a state-constrained oscillator).

How Opti states each problem. The same NLP: ocpkit's IPOPT transcription of the problem
(its variables ``w``, parameters ``p``, cost ``f`` and constraints ``g``) handed to Opti
as one function ``(w, p) -> (f, g)``, a vector variable, its bounds and the constraint
bounds as ``opti.bounded`` rows (simple bounds included, as an Opti user writes them),
``expand=True``, IPOPT's defaults at print level 0, and ocpkit's start vector as
``set_initial``. So both sides solve the same NLP from the same point: what differs is
the engine (solver choice, options, call path). Opti's first solve counts its own build
(``Opti`` statement + ``solve``), not the transcription of the expressions, which favours
Opti slightly.

Columns: the solver the default path ran, iterations (ocpkit / Opti), the first solve
(a new OCP: build + solve; Opti: statement + solve), the median re-solve (the same
start; ocpkit's ``solve`` again, Opti's ``solve`` again), their ratio Opti / ocpkit,
the default path's re-solve once ``jit="auto"``'s background compile has switched it to
compiled functions (the benchmark waits for each compile before it goes on, so that no
compiler runs beside a measurement) and its ratio to Opti, ocpkit with
``solver="ipopt"`` (the default before ``"auto"``: first solve and re-solve),
the cost of both. ``--jit`` adds ocpkit's re-solve with ``jit=True`` (compiled functions,
standing in for ``jit="auto"``'s compiled re-solves; the first compile is not timed).
The geometric mean of the ratios ends the table.

For P1 one re-solve of the default path is broken down: function evaluations (IPOPT's
``t_wall_nlp_*``), linear algebra (IPOPT's ``LinearSystem*`` timing statistics), the rest
of the solver call (solver overhead) and Python (ocpkit around the solver call: start
point, bounds, the start-point guard, the Solution), next to the limit that the flop
count of the KKT systems gives (see `kkt_flops`). IPOPT's timers undercount MUMPS, so
where Linux ``perf`` can sample, a loop of P1 re-solves is also broken down by where its
CPU samples fall (`_perf_profile`: linear algebra, functions, solver, memory, Python).

Run: ``python benchmarks/default_path.py [--repeats 7] [--quick] [--jit] [--json]``
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from _perf_profile import sampled_breakdown  # noqa: E402
from _users import USERS  # noqa: E402

from ocpkit.bench import get_problem, make_transcription, parse_method, problems  # noqa: E402
from ocpkit.ocp import OCP  # noqa: E402

#: The library's transcription here (the first of the bench harness's defaults with RK4).
LIBRARY_SPEC = {**parse_method("ms-rk4"), "N": 50}
QUICK = ("p1-alpha1", "bryson-denham", "brachistochrone", "P1 (users)", "min-time car",
         "oscillator, |v| <= 0.5")
#: Sustained flop rate assumed for the limit [flop/s]: small dense blocks on one core.
FLOP_RATE = 1e9
#: Re-solves of P1 sampled by perf for the breakdown.
SAMPLED_LOOPS = 300


def cases(quick: bool) -> list[tuple[str, Callable[[], OCP], Callable[[], Any], Any]]:
    """``(name, make OCP, make transcription, guess)`` of every problem measured."""
    out = []
    for name in problems():
        p = get_problem(name)
        if not isinstance(p.build(), OCP):
            print(f"skipped: {name} (phases: Opti would need the junctions stated again)")
            continue
        out.append((name, p.build, lambda: make_transcription(LIBRARY_SPEC),
                    p.initial_guess(LIBRARY_SPEC)))
    for name, (make, tr) in USERS.items():
        out.append((name, make, tr, None))
    return [c for c in out if not quick or c[0] in QUICK]


# -- ocpkit ---------------------------------------------------------------------------------
def ocpkit_side(make, make_tr, guess, repeats: int, jit: bool) -> dict:
    t0 = time.perf_counter()
    ocp = make()
    tr = make_tr()
    sol = ocp.solve(tr, guess=guess)
    first = time.perf_counter() - t0
    times, sol = T.repeat(lambda: ocp.solve(tr, guess=guess), repeats)
    settled = _settled(ocp, tr, guess, repeats)
    t0 = time.perf_counter()
    ipopt_ocp = make()
    ipopt_ocp.solve(tr, solver="ipopt", guess=guess)
    ipopt_first = time.perf_counter() - t0
    ipopt, _ = T.repeat(lambda: ipopt_ocp.solve(tr, solver="ipopt", guess=guess), repeats)
    out = {"solver": sol.stats.solver, "choice": sol.stats.solver_choice,
           "iterations": sol.stats.iterations, "first": first, "resolve": T.median(times),
           "cost": sol.cost, "success": sol.success, "ipopt_first": ipopt_first,
           "ipopt_resolve": T.median(ipopt), "settled": settled}
    if jit:
        ocp.solve(tr, solver=sol.stats.solver, guess=guess, jit=True)  # compiles (cached)
        jt, _ = T.repeat(lambda: ocp.solve(tr, solver=sol.stats.solver, guess=guess,
                                           jit=True), repeats)
        out["resolve_jit"] = T.median(jt)
    return out


def _settled(ocp: OCP, tr: Any, guess: Any, repeats: int) -> float | None:
    """The default path's median re-solve once ``jit="auto"``'s background compile has
    switched it to compiled functions [s]; None if nothing was compiled (a small NLP,
    ``$OCPKIT_JIT=off``, no compiler). Waits for the compile (up to 15 min), so that it
    never runs beside the next measurement.
    """
    nlp = ocp.build(tr)
    auto = nlp.compiling
    if auto is not None:  # still compiling (else switched already, or never compiled)
        if auto.job is None or auto.job.wait(900.0) is None:
            return None
        ocp.solve(tr, guess=guess)  # switches
    if not isinstance(nlp.source, str):  # a compiled library's path, else the expressions
        return None
    times, _ = T.repeat(lambda: ocp.solve(tr, guess=guess), repeats)
    return T.median(times)


# -- Opti -----------------------------------------------------------------------------------
def same_nlp(make, make_tr, guess) -> dict:
    """ocpkit's IPOPT NLP of the problem as numbers and one function, and its start."""
    ocp = make()
    nlp = ocp.build(make_tr(), "ipopt")
    w0, _ = ocp.statement.start(nlp, guess)
    lbx, ubx, lbg, ubg = ocp.statement.bounds(nlp)
    fg = ca.Function("fg", [nlp.w, nlp.p], [nlp.f, nlp.g])
    return {"fg": fg, "w0": w0, "p": ocp.statement.parameter_values, "lbx": lbx, "ubx": ubx,
            "lbg": lbg, "ubg": ubg, "mx": isinstance(nlp.w, ca.MX)}


def _rows(opti: ca.Opti, lb: np.ndarray, expr: Any, ub: np.ndarray) -> None:
    keep = np.nonzero(np.isfinite(lb) | np.isfinite(ub))[0]
    if keep.size:
        idx = [int(i) for i in keep]
        opti.subject_to(opti.bounded(ca.DM(lb[keep]), expr[idx], ca.DM(ub[keep])))


def opti_side(nlp: dict, repeats: int) -> dict:
    def state() -> tuple[ca.Opti, Any, Any]:
        opti = ca.Opti()
        w = opti.variable(nlp["w0"].size)
        p = ca.DM(nlp["p"]) if nlp["p"].size == 0 else opti.parameter(nlp["p"].size)
        f, g = nlp["fg"](w, p)
        opti.minimize(f)
        _rows(opti, nlp["lbx"], w, nlp["ubx"])
        _rows(opti, nlp["lbg"], g, nlp["ubg"])
        if nlp["p"].size:
            opti.set_value(p, nlp["p"])
        opti.set_initial(w, nlp["w0"])
        opti.solver("ipopt", {"expand": not nlp["mx"], "print_time": False},
                    {"print_level": 0, "sb": "yes"})
        return opti, w, f

    t0 = time.perf_counter()
    opti, w, f = state()
    sol = opti.solve_limited()
    first = time.perf_counter() - t0

    def again():
        opti.set_initial(w, nlp["w0"])
        return opti.solve_limited()

    times, sol = T.repeat(again, repeats)
    stats = sol.stats()
    return {"iterations": int(stats["iter_count"]), "first": first,
            "resolve": T.median(times), "cost": float(sol.value(f)),
            "success": bool(stats["success"])}


# -- P1's breakdown -------------------------------------------------------------------------
def kkt_flops(N: int, nx: int, nu: int) -> float:
    """Flops of one Newton step of a stage-wise KKT system, factorized by a banded LDL^T.

    The KKT matrix of N stages orders per stage the state (nx), control (nu) and the
    dynamics multipliers (nx): ``n = N (2 nx + nu)`` rows and half bandwidth
    ``b = 2 nx + nu`` (a stage couples to the next one's state only). A banded LDL^T takes
    ``n b^2`` flops and its two triangular solves ``4 n b``:
    ``flops = N (2 nx + nu)^3 + 4 N (2 nx + nu)^2``.
    """
    s = 2 * nx + nu
    return N * s ** 3 + 4 * N * s ** 2


def _captured(fn: Callable[[], Any]) -> tuple[Any, str]:
    """``fn()`` and what it printed on file descriptor 1 (IPOPT prints there, not Python)."""
    fd, path = tempfile.mkstemp()
    saved = os.dup(1)
    sys.stdout.flush()
    os.dup2(fd, 1)
    try:
        out = fn()
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(fd)
    with open(path) as fh:
        text = fh.read()
    os.unlink(path)
    return out, text


def _timing_statistics(text: str) -> dict[str, float]:
    """IPOPT's timing statistics (wall seconds by entry) from its printed output."""
    return {m.group(1): float(m.group(2)) for m in
            re.finditer(r"^\s*(\w+)\.+:\s+[\d.]+ \(sys:\s+[\d.]+ wall:\s+([\d.]+)\)", text, re.M)}


def p1_breakdown(repeats: int) -> dict:
    """One re-solve of P1's default path split into its parts [s], and the limit.

    All parts come from the same re-solves (medians over the repeats): ocpkit's
    ``solve`` is timed whole, and its solver call inside it (`NLP.call`, wrapped with a
    timer for the measurement), so Python (start point, bounds, the start-point guard,
    the Solution) is the difference. Inside the solver call, CasADi's statistics give the
    function evaluations (``t_wall_nlp_*``; through a ``FunctionBuffer`` they add up over
    the calls, so each call's is the difference to the previous one's). The linear algebra
    comes from one extra call per repeat on a second instance with IPOPT's timing statistics on
    (``LinearSystem*``; the same iterations); the solver's own overhead is the rest.
    """
    make, make_tr = USERS["P1 (users)"]
    ocp, tr = make(), make_tr()
    sol = ocp.solve(tr)
    solver = sol.stats.solver
    nlp = ocp.build(tr, solver)
    timed = ocp.build(tr, solver, {"ipopt.print_timing_statistics": "yes",
                                   "ipopt.print_level": 3})
    w0, _ = ocp.statement.start(nlp, None)
    lbx, ubx, lbg, ubg = ocp.statement.bounds(nlp)
    inputs = dict(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=ocp.statement.parameter_values)
    parts: dict[str, list[float]] = {k: [] for k in ("total", "call", "functions",
                                                      "linear_algebra", "timed_call")}
    inner: dict[str, Any] = {}
    call = nlp.call

    def timed_inner(inputs: dict, *, warm: bool = False) -> tuple[dict, dict]:
        t0 = time.perf_counter()
        out = call(inputs, warm=warm)
        inner["call"], inner["stats"] = time.perf_counter() - t0, out[1]
        return out

    def functions(stats: dict) -> float:
        return sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))

    nlp.call = timed_inner  # type: ignore[method-assign]
    try:
        ocp.solve(tr)
        before = functions(inner["stats"])
        for _ in range(repeats):
            t0 = time.perf_counter()
            ocp.solve(tr)
            parts["total"].append(time.perf_counter() - t0)
            parts["call"].append(inner["call"])
            now = functions(inner["stats"])
            parts["functions"].append(now - before if now >= before else now)
            before = now
            t0 = time.perf_counter()
            (_, stats), text = _captured(lambda: timed.call(dict(inputs)))
            parts["timed_call"].append(time.perf_counter() - t0)
            parts["linear_algebra"].append(sum(v for k, v in _timing_statistics(text).items()
                                               if k.startswith("LinearSystem")))
    finally:
        del nlp.call
    med = {k: float(np.median(v)) for k, v in parts.items()}
    model = ocp.model
    flops = kkt_flops(tr.N, model.nx, model.nu)
    return {"solver": solver, "iterations": sol.stats.iterations, "total": med["total"],
            "functions": med["functions"], "linear_algebra": med["linear_algebra"],
            "solver_overhead": max(med["call"] - med["functions"] - med["linear_algebra"], 0.0),
            "python": max(med["total"] - med["call"], 0.0),
            "flops_per_step": flops, "limit": sol.stats.iterations * flops / FLOP_RATE,
            "N": tr.N, "nx": model.nx, "nu": model.nu}


def _ms(v: float | None) -> str:
    return "-" if v is None else f"{1e3 * v:.2f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="re-solves per side (median)")
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--jit", action="store_true", help="add re-solves with jit=True")
    ap.add_argument("--json", action="store_true", help="print the records as JSON too")
    args = ap.parse_args(argv)
    print(T.blas_report())
    records, rows, ratios, settled_ratios = [], [], [], []
    for name, make, make_tr, guess in cases(args.quick):
        ours = ocpkit_side(make, make_tr, guess, args.repeats, args.jit)
        theirs = opti_side(same_nlp(make, make_tr, guess), args.repeats)
        ratio = theirs["resolve"] / ours["resolve"]
        ratios.append(ratio)
        best = ours["settled"] if ours["settled"] is not None else ours["resolve"]
        settled_ratios.append(theirs["resolve"] / best)
        records.append({"problem": name, "ocpkit": ours, "opti": theirs, "ratio": ratio})
        rows.append([name, ours["solver"], f"{ours['iterations']} / {theirs['iterations']}",
                     f"{_ms(ours['first'])} / {_ms(theirs['first'])}",
                     f"{_ms(ours['resolve'])} / {_ms(theirs['resolve'])}", f"{ratio:.2f}x",
                     _ms(ours["settled"]), f"{settled_ratios[-1]:.2f}x",
                     f"{_ms(ours['ipopt_first'])} / {_ms(ours['ipopt_resolve'])}"]
                    + ([_ms(ours.get("resolve_jit"))] if args.jit else [])
                    + [f"{ours['cost']:.8g} / {theirs['cost']:.8g}"
                       + ("" if ours["success"] and theirs["success"] else " (a failure)")])
        print(f"  {name}: {ours['choice']}", flush=True)
    heads = ["problem", "default ran", "iterations ocpkit / Opti", "first ms ocpkit / Opti",
             "re-solve ms ocpkit / Opti", "Opti / ocpkit", "compiled re-solve ms",
             "Opti / compiled",
             "ocpkit IPOPT first / re-solve ms"] + (
        ["re-solve ms jit"] if args.jit else []) + ["cost ocpkit / Opti"]
    print(T.format_table(heads, rows))
    geo = math.exp(sum(math.log(r) for r in ratios) / len(ratios))
    print(f"geometric mean of Opti / ocpkit re-solve: {geo:.2f}x over {len(ratios)} problems "
          f"(target >= 3x; each >= 2x: {sum(r >= 2 for r in ratios)} of {len(ratios)})")
    geo_settled = math.exp(sum(math.log(r) for r in settled_ratios) / len(settled_ratios))
    print(f"once jit='auto' has switched to compiled functions: {geo_settled:.2f}x "
          f"(each >= 2x: {sum(r >= 2 for r in settled_ratios)} of {len(settled_ratios)}; "
          "a problem with nothing compiled counts with its interpreted re-solve)")
    b = p1_breakdown(args.repeats)
    print(f"\nP1 (N = {b['N']}, nx = {b['nx']}, nu = {b['nu']}), one re-solve of the default "
          f"path ({b['solver']}, {b['iterations']} iterations): {_ms(b['total'])} ms")
    for part in ("functions", "linear_algebra", "solver_overhead", "python"):
        print(f"  {part.replace('_', ' '):16s} {_ms(b[part]):>8s} ms  "
              f"({100 * b[part] / b['total']:.0f} %)")
    print("  (functions and Python from the same re-solves; linear algebra from IPOPT's "
          "timing statistics of an extra call, whole ms)")
    sampled = sampled_breakdown("P1 (users)", SAMPLED_LOOPS, {"OCPKIT_JIT": "off"})
    if sampled is None:
        print("  (no sampled breakdown: Linux perf is not available here)")
    else:
        per_solve, pct = sampled
        print(f"  sampled with perf over {SAMPLED_LOOPS} re-solves ({_ms(per_solve)} ms each; "
              "interpreted functions; IPOPT's timers above undercount MUMPS):")
        for part, share in sorted(pct.items(), key=lambda kv: -kv[1]):
            print(f"    {part:16s} {share:5.1f} %  ({1e3 * per_solve * share / 100:.2f} ms)")
        b["sampled"] = {"per_solve": per_solve, "percent": pct}
    print(f"  limit: {b['iterations']} Newton steps x {b['flops_per_step']:.3g} flops "
          f"(N (2 nx + nu)^3 + 4 N (2 nx + nu)^2) at {FLOP_RATE:.0e} flop/s = "
          f"{1e6 * b['limit']:.0f} us ({b['total'] / b['limit']:.0f}x below today's re-solve)")
    if args.json:
        print(json.dumps({"records": records, "geomean": geo, "p1": b}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
