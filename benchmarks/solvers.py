"""IPOPT against fatrop on P1 and the P3 plan (N = 50, Euler multiple shooting), in one run.

For each problem and solver: the build time, the median of repeated cold solves from a fixed
guess, the median of warm re-solves after a small parameter change (a Solution as guess),
iterations and the optimum reached, with fatrop's times as ratios to IPOPT's.

Guesses. P1: ocpkit's default (the straight line projected off the obstacle). P3: the plan
has many local optima (one per pair of nodes straddling the obstacle); from the bump guess
of `ocpkit.bench.reference.p3_guess` IPOPT reaches the spec's optimum and fatrop another one,
so P3 is also timed from a "dense" guess (collocation with the obstacle enforced between the
nodes, solved once beforehand), from which both reach the spec's optimum.

Run: ``python benchmarks/solvers.py [--repeats 20] [--json]``
"""

from __future__ import annotations

import argparse
import json
import sys

import _timing as T

T.pin_blas_env(1)

from ocpkit.bench.reference import p1_ocp, p3_guess, p3_ocp  # noqa: E402
from ocpkit.ocp import DirectCollocation, MultipleShooting  # noqa: E402

SOLVERS = ("ipopt", "fatrop")


def measure(make, guess, pname: str, value: float, solver: str, repeats: int) -> dict:
    ocp = make()
    tr = MultipleShooting(N=50, integrator="euler")
    first = ocp.solve(tr, solver=solver, guess=guess)
    cold, sol = T.repeat(lambda: ocp.solve(tr, solver=solver, guess=guess), repeats)
    ocp.set_parameter(pname, 1.01 * value)
    warm, wsol = T.repeat(lambda: ocp.solve(tr, solver=solver, guess=sol), repeats)
    return {"solver": solver, "build": first.stats.build_time, "solve": T.median(cold),
            "warm": T.median(warm), "iterations": sol.stats.iterations,
            "warm_iterations": wsol.stats.iterations, "tf": sol.tf, "cost": sol.cost,
            "success": sol.success and wsol.success}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    dense = p3_ocp().solve(DirectCollocation(N=50, path_at_collocation=True), guess=p3_guess())
    cases = [
        ("P1 alpha=1", lambda: p1_ocp(1.0), None, "alpha", 1.0),
        ("P3 plan, bump guess", lambda: p3_ocp(weight=1.0), p3_guess(), "weight", 1.0),
        ("P3 plan, dense guess", lambda: p3_ocp(weight=1.0), dense, "weight", 1.0),
    ]
    rows, out = [], []
    for name, make, guess, pname, value in cases:
        base = None
        for solver in SOLVERS:
            m = measure(make, guess, pname, value, solver, args.repeats)
            m["problem"] = name
            out.append(m)
            base = m if solver == "ipopt" else base
            rows.append([name, solver, T.fmt_time(m["build"]), T.fmt_time(m["solve"]),
                         T.ratio(m["solve"], base["solve"]), T.fmt_time(m["warm"]),
                         T.ratio(m["warm"], base["warm"]),
                         f"{m['iterations']}/{m['warm_iterations']}",
                         f"{m['tf']:.6f}", f"{m['cost']:.6f}", "yes" if m["success"] else "NO"])
    if args.json:
        print(json.dumps({"blas": T.blas_report(), "repeats": args.repeats, "rows": out}))
        return 0
    print(f"IPOPT vs fatrop, N = 50 Euler multiple shooting; medians of {args.repeats}")
    print(T.blas_report())
    print(T.format_table(["problem", "solver", "build", "solve", "ratio", "warm", "ratio",
                          "iter cold/warm", "tf", "cost", "ok"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
