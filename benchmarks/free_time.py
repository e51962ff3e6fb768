"""Free-time problems: IPOPT against fatrop (ocpkit's defaults and variants) from the same
start, on every free-time problem of the bench library and the users' ones, in one run.

This is the data behind the ``"free time"`` row of ``solver="auto"``'s rule
(``ocpkit.ocp.solvers.auto.RULES``). Problems: every single-phase bench-library problem
with a free final time (``ocpkit.bench.problems()``, from the problem's own guess for the
transcription) and the free-time users' problems of ``benchmarks/_users.py`` (P1, the
minimum-time car; ocpkit's default guess), each under ms-euler, ms-rk4 and dc-radau3 at
N = 30, 50 and 100 (``ocpkit.bench.parse_method`` / ``make_transcription``).

Solvers (`VARIANTS`): IPOPT (``solver="ipopt"``), fatrop with ocpkit's defaults, and
fatrop with a smaller initial barrier parameter (``fatrop.mu_init``: fatrop's default
in CasADi's plugin is 0.1, IPOPT's too; 1e-2 and 1e-3 weight the barrier less from the
first iteration on, which changes the path through a nonconvex problem, not the
optimality conditions it ends at). A last row, not a candidate, runs IPOPT on the NLP layout
that fatrop is given (the final time a state at every stage): it separates what the
layout changes from what fatrop's iterations change.

Per case and solver: the cost, success, iterations and the median re-solve (the same start
each time, the NLP built once). A fatrop failure counts as what ``solver="auto"`` does with
it: IPOPT solves again, so its time is fatrop's failed try plus IPOPT's re-solve and its
cost IPOPT's. Per variant the summary counts the cases where it ends at the same optimum
as IPOPT (1e-6 relative to ``max(1, |cost|)``), a better one, a worse one, or falls back;
the cases where IPOPT fails and the variant does not count as better. It ends with the
geometric means of the time ratios variant / IPOPT, of the re-solve (the fallback's time
included) and of the first solve (build + solve), and the
worse cases on the slow test's grid (library problems, ms-rk4 and dc-radau3 at N = 50:
``tests/ocp/test_auto.py``), where a pick may not lose.

Run: ``python benchmarks/free_time.py [--repeats 3] [--quick] [--json]``
(``--quick``: ms-rk4 and dc-radau3 at N = 50 only).
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Mapping  # noqa: E402
from dataclasses import replace  # noqa: E402
from typing import Any  # noqa: E402

from _users import USERS  # noqa: E402

from ocpkit.bench import get_problem, make_transcription, parse_method, problems  # noqa: E402
from ocpkit.ocp import OCP, SOLVERS, Solver  # noqa: E402

METHODS = ("ms-euler", "ms-rk4", "dc-radau3")
NS = (30, 50, 100)
QUICK_METHODS = ("ms-rk4", "dc-radau3")
QUICK_NS = (50,)
#: The slow test's grid: library problems under these methods at this N may not lose.
TEST_METHODS = ("ms-rk4", "dc-radau3")
TEST_N = 50
#: Relative cost difference (to ``max(1, |IPOPT's cost|)``) that counts as the same optimum.
SAME = 1e-6

#: IPOPT on the stage-wise layout that fatrop is given (the final time carried as a state
#: at every stage, its equalities linking the stages): which optimum a path ends in
#: depends on the layout as well as on the solver.
IPOPT_STAGEWISE = replace(SOLVERS["ipopt"], name="ipopt_stagewise", stagewise=True)

#: label -> (solver, solver_options); the first is the reference.
VARIANTS: dict[str, tuple[str | Solver, Mapping[str, Any] | None]] = {
    "ipopt": ("ipopt", None),
    "fatrop": ("fatrop", None),
    "fatrop mu 1e-2": ("fatrop", {"fatrop.mu_init": 1e-2}),
    "fatrop mu 1e-3": ("fatrop", {"fatrop.mu_init": 1e-3}),
    "ipopt, fatrop's layout": (IPOPT_STAGEWISE, None),
}


def _free(ocp: OCP) -> bool:
    return bool(ocp.statement.horizon.free)


def cases() -> list[tuple[str, bool, Callable[[], OCP], Callable[[dict], Any]]]:
    """``(name, in the library, make OCP, guess for a spec)`` of every free-time problem."""
    out: list[tuple[str, bool, Callable[[], OCP], Callable[[dict], Any]]] = []
    for name in problems():
        p = get_problem(name)
        built = p.build()
        if isinstance(built, OCP) and _free(built):
            out.append((name, True, p.build, p.initial_guess))
    for name, (make, _) in USERS.items():
        if _free(make()):
            out.append((name, False, make, lambda spec: None))
    return out


def measure(make: Callable[[], OCP], spec: dict, guess: Any, solver: str | Solver,
            options: Mapping[str, Any] | None, repeats: int) -> dict:
    """One solver on one case: the first solve (build + solve), then `repeats` re-solves."""
    ocp = make()
    tr = make_transcription(spec)
    t0 = time.perf_counter()
    try:
        sol = ocp.solve(tr, solver=solver, guess=guess, solver_options=options)
    except (RuntimeError, ValueError) as exc:  # the solver cannot take the problem
        return {"success": False, "status": f"{type(exc).__name__}: {str(exc)[:60]}",
                "cost": math.nan, "iterations": 0, "first": time.perf_counter() - t0,
                "resolve": time.perf_counter() - t0}
    first = time.perf_counter() - t0
    times, sol = T.repeat(lambda: ocp.solve(tr, solver=solver, guess=guess,
                                            solver_options=options), repeats)
    cost = float(sol.cost)
    return {"success": bool(sol.success) and math.isfinite(cost), "status": sol.status,
            "cost": cost, "iterations": int(sol.stats.iterations), "first": first,
            "resolve": T.median(times)}


def verdict(ref: dict, got: dict) -> str:
    """``"same"``, ``"better"``, ``"worse"``, ``"fallback"`` or ``"both fail"`` of `got`
    against the reference `ref` (IPOPT).
    """
    if not got["success"]:
        return "both fail" if not ref["success"] else "fallback"
    if not ref["success"]:
        return "better"
    rel = (got["cost"] - ref["cost"]) / max(1.0, abs(ref["cost"]))
    return "same" if abs(rel) <= SAME else ("better" if rel < 0 else "worse")


def effective_time(ref: dict, got: dict) -> float:
    """What ``solver="auto"`` with this variant costs a re-solve: a failure adds IPOPT's."""
    return got["resolve"] + (0.0 if got["success"] else ref["resolve"])


def run(quick: bool, repeats: int, only: list[str] | None) -> list[dict]:
    methods, ns = (QUICK_METHODS, QUICK_NS) if quick else (METHODS, NS)
    records = []
    for name, library, make, guess_for in cases():
        if only and name not in only:
            continue
        for method in methods:
            for N in ns:
                spec = {**parse_method(method), "N": N}
                guess = guess_for(spec)
                rec: dict[str, Any] = {"problem": name, "library": library,
                                       "method": method, "N": N}
                for label, (solver, options) in VARIANTS.items():
                    rec[label] = measure(make, spec, guess, solver, options, repeats)
                ref = rec["ipopt"]
                for label in list(VARIANTS)[1:]:
                    rec[label]["verdict"] = verdict(ref, rec[label])
                    rec[label]["effective"] = effective_time(ref, rec[label])
                records.append(rec)
                cells = "  ".join(
                    f"{label}: {r['cost']:.10g} {'ok' if r['success'] else r['status']} "
                    f"{r['iterations']} it {1e3 * r['resolve']:.1f} ms"
                    + (f" [{r['verdict']}]" if "verdict" in r else "")
                    for label, r in ((lab, rec[lab]) for lab in VARIANTS))
                print(f"  {name} {method} N={N}: {cells}", flush=True)
    return records


def summary(records: list[dict]) -> list[list[str]]:
    """Per variant (fatrop's, and IPOPT on fatrop's layout): verdict counts, the
    geometric means of its re-solve (a fallback's included) and first solve (build +
    solve) over IPOPT's, and its worse cases on the test grid.
    """
    rows = []
    for label in list(VARIANTS)[1:]:
        counts = {k: 0 for k in ("same", "better", "worse", "fallback", "both fail")}
        logs, firsts, worse_on_test = [], [], []
        for rec in records:
            got, ref = rec[label], rec["ipopt"]
            counts[got["verdict"]] += 1
            if ref["success"]:
                logs.append(math.log(got["effective"] / ref["resolve"]))
                firsts.append(math.log(got["first"] / ref["first"]))
            if got["verdict"] == "worse" and rec["library"] and rec["N"] == TEST_N \
                    and rec["method"] in TEST_METHODS:
                worse_on_test.append(f"{rec['problem']} {rec['method']}")
        geo = math.exp(sum(logs) / len(logs)) if logs else math.nan
        geo_first = math.exp(sum(firsts) / len(firsts)) if firsts else math.nan
        rows.append([label, counts["same"], counts["better"], counts["worse"],
                     counts["fallback"], counts["both fail"], f"{geo:.2f}x",
                     f"{geo_first:.2f}x",
                     ", ".join(worse_on_test) or "none"])
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="re-solves per solver (median)")
    ap.add_argument("--quick", action="store_true",
                    help=f"only {', '.join(QUICK_METHODS)} at N = {QUICK_NS[0]}")
    ap.add_argument("--only", nargs="*", help="only these problems")
    ap.add_argument("--json", action="store_true", help="print the records as JSON too")
    args = ap.parse_args(argv)
    print(T.blas_report())
    records = run(args.quick, args.repeats, args.only)
    heads = ["problem", "method", "N"] + [
        f"{label}: cost / it / re-solve ms" for label in VARIANTS]
    rows = []
    for rec in records:
        row = [rec["problem"], rec["method"], rec["N"]]
        for label in VARIANTS:
            r = rec[label]
            cell = (f"{r['cost']:.10g}" if r["success"] else f"fail ({r['status']})") + \
                f" / {r['iterations']} / {1e3 * r['resolve']:.1f}"
            if "verdict" in r and r["verdict"] != "same":
                cell += f" [{r['verdict']}]"
            row.append(cell)
        rows.append(row)
    print(T.format_table(heads, rows))
    print(f"\nagainst IPOPT over {len(records)} cases (same: {SAME:g} relative; a fatrop "
          "failure falls back to IPOPT: its time is the failed try plus IPOPT's)")
    print(T.format_table(["variant", "same", "better", "worse", "fallback", "both fail",
                          "geomean re-solve / IPOPT", "geomean first solve / IPOPT",
                          f"worse on the test grid (library, N = {TEST_N})"],
                         summary(records)))
    if args.json:
        print(json.dumps(records, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
