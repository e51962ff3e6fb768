"""Phases (issue 13): a two-phase trajectory against the same problem written as one phase.

Two problems, each once as one OCP with ``2 N`` intervals and once as a two-phase
`Trajectory` with ``N`` intervals per phase: about the same NLP (the two-phase one has one
more node, one more final time and the junction rows):

- ``di``: the minimum-time double integrator of the bench library (0 -> 1 at rest, |u| <= 1,
  tf* = 2), split at pos = 0.5 (the switch: phase 0 accelerates, phase 1 brakes);
- ``brach``: the brachistochrone and ``brachistochrone-2phase`` (junction free in time and
  space). Its junction can slide along the optimal curve at no cost, a one-dimensional
  family of optima: IPOPT takes about twice the iterations there (fatrop does not).
 Medians of ``--repeats`` fresh builds (new objects
each, nothing cached) and of ``--repeats`` re-solves of one built NLP from the default
guess, in one run; the ratio is two-phase / one-phase (target: within 1.3x).

Run: ``python benchmarks/phases.py [--N 50] [--repeats 7] [--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

from ocpkit.bench import problems  # noqa: E402
from ocpkit.ocp import DirectCollocation, MultipleShooting  # noqa: E402

QUIET = {"print_time": False}
CASES = {  # name: (transcription factory of N, solver, options)
    "ms-rk4-ipopt": (lambda n: MultipleShooting(N=n, integrator="rk4"), "ipopt",
                     {**QUIET, "ipopt.print_level": 0}),
    "dc-ipopt": (lambda n: DirectCollocation(N=n), "ipopt", {**QUIET, "ipopt.print_level": 0}),
    "ms-rk4-fatrop": (lambda n: MultipleShooting(N=n, integrator="rk4"), "fatrop",
                      {**QUIET, "fatrop.print_level": 0}),
}


def _one(build, tr, solver, options, repeats: int) -> dict:
    builds = []
    for _ in range(repeats):
        problem = build()
        t0 = time.perf_counter()
        problem.build(tr, solver, options)
        builds.append(time.perf_counter() - t0)
    problem = build()
    sol = problem.solve(tr, solver, options)
    solves = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = problem.solve(tr, solver, options)
        solves.append(time.perf_counter() - t0)
    return {"build_s": T.median(builds), "solve_s": T.median(solves), "cost": sol.cost,
            "success": bool(sol.success), "iterations": sol.stats.iterations}


def _di_two_phases():
    from ocpkit.bench._library import _double_integrator_1d
    from ocpkit.ocp import OCP, FreeTime, Trajectory

    a = OCP(_double_integrator_1d(1.0), horizon=FreeTime(guess=1.5, lower=0.0))
    b = OCP(_double_integrator_1d(1.0), horizon=FreeTime(guess=1.5, lower=0.0))
    a.initial_state([0.0, 0.0])
    a.final_state(pos=0.5)
    b.final_state([1.0, 0.0])
    for o in (a, b):
        o.bound_control("u", -1.0, 1.0)
        o.minimize(terminal=lambda xf, tf: tf)
    return Trajectory([a, b])


def measure(N: int, repeats: int) -> dict:
    lib = problems()
    pairs = {"di": (lib["di-min-time"].build, _di_two_phases),
             "brach": (lib["brachistochrone"].build, lib["brachistochrone-2phase"].build)}
    out = {}
    for problem, (one, two) in pairs.items():
        for name, (make, solver, options) in CASES.items():
            single = _one(one, make(2 * N), solver, options, repeats)
            phased = _one(two, make(N), solver, options, repeats)
            out[f"{problem} {name}"] = {
                "one_phase": single, "two_phases": phased,
                "build_ratio": phased["build_s"] / single["build_s"],
                "solve_ratio": phased["solve_s"] / single["solve_s"]}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--N", type=int, default=50, help="intervals per phase")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    res = measure(args.N, args.repeats)
    if args.json:
        print(json.dumps(res))
        return
    print(T.blas_report())
    rows = []
    for name, r in res.items():
        a, b = r["one_phase"], r["two_phases"]
        rows.append([name, T.fmt_time(a["build_s"]), T.fmt_time(b["build_s"]),
                     f"{r['build_ratio']:.2f}x", T.fmt_time(a["solve_s"]),
                     T.fmt_time(b["solve_s"]), f"{r['solve_ratio']:.2f}x",
                     f"{a['iterations']}/{b['iterations']}", f"{a['cost']:.6f}/{b['cost']:.6f}"])
    print(T.format_table(["case", f"build 1x{2 * args.N}", f"build 2x{args.N}", "ratio",
                          "solve 1", "solve 2", "ratio", "iter 1/2", "cost 1/2"], rows))


if __name__ == "__main__":
    main()
