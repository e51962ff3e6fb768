"""P1 and P3 build and solve times of whichever ocpkit is importable: for A/B runs across commits.

Medians of ``--repeats`` fresh builds (a new OCP each, so nothing is cached) and of
``--repeats`` re-solves of one built NLP: P1 with multiple shooting (Euler, N = 50) on IPOPT
and fatrop and collocation (N = 50) on IPOPT; P3 with multiple shooting (Euler, N = 50) on
IPOPT and fatrop. The integrator is named, so a change of the default does not change the
case. Compare two commits on a loaded machine by running this script alternately against
each (``PYTHONPATH=<other tree> python benchmarks/build_solve.py``), several rounds, and
comparing medians of the same round.

Run: ``python benchmarks/build_solve.py [--repeats R] [--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from ocpkit.bench.reference import p1_ocp, p3_ocp  # noqa: E402
from ocpkit.ocp import DirectCollocation, MultipleShooting  # noqa: E402

CASES = {
    "p1-ms-euler-ipopt": (p1_ocp, lambda: MultipleShooting(N=50, integrator="euler"), "ipopt"),
    "p1-ms-euler-fatrop": (p1_ocp, lambda: MultipleShooting(N=50, integrator="euler"), "fatrop"),
    "p1-dc-ipopt": (p1_ocp, lambda: DirectCollocation(N=50, path_at="nodes"), "ipopt"),
    "p3-ms-euler-ipopt": (p3_ocp, lambda: MultipleShooting(N=50, integrator="euler"), "ipopt"),
    "p3-ms-euler-fatrop": (p3_ocp, lambda: MultipleShooting(N=50, integrator="euler"), "fatrop"),
}


def measure(repeats: int) -> dict:
    out = {}
    for name, (problem, make, solver) in CASES.items():
        try:
            make()
        except TypeError:  # a tree before `path_at`: its default is the nodes
            make = (lambda: DirectCollocation(N=50))  # noqa: E731
        builds, solves = [], []
        for _ in range(repeats):
            ocp = problem()
            t0 = time.perf_counter()
            ocp.build(make(), solver)
            builds.append(time.perf_counter() - t0)
        ocp.solve(make(), solver)
        for _ in range(repeats):
            t0 = time.perf_counter()
            sol = ocp.solve(make(), solver)
            solves.append(time.perf_counter() - t0)
        out[name] = {"build_s": statistics.median(builds), "solve_s": statistics.median(solves),
                     "cost": sol.cost, "success": sol.success}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    res = measure(args.repeats)
    if args.json:
        print(json.dumps(res))
        return
    for name, r in res.items():
        print(f"{name:20s} build {1e3 * r['build_s']:8.2f} ms  solve {1e3 * r['solve_s']:8.2f} ms  "
              f"cost {r['cost']:.6f}")


if __name__ == "__main__":
    main()
