"""Which default integrator for `MultipleShooting`: accuracy per cost, Euler against RK4.

For the P1 unicycle (spec, alpha = 1) and a cart-pole swing-up, each integrator at a few
N: the solve's wall time (median of `--repeats`, build excluded) and the plan's true error
(the final-state miss of an accurate CVODES re-simulation, `Solution.verdict`). The default
is the integrator that reaches a given error for the least time.

    python benchmarks/default_integrator.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ocpkit.bench.reference import p1_ocp  # noqa: E402
from ocpkit.ocp import MultipleShooting  # noqa: E402
from tests._cartpole import swing_up  # noqa: E402

QUIET = {"ipopt.print_level": 0, "print_time": False}


def run(name, make, integrator, N, repeats):
    ocp = make()
    tr = MultipleShooting(N=N, integrator=integrator)
    sol = ocp.solve(tr, solver_options=QUIET)  # builds
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = ocp.solve(tr, solver_options=QUIET)
        times.append(time.perf_counter() - t0)
    v = sol.verdict
    print(f"{name:9s} {integrator:6s} N={N:4d}  solve {statistics.median(times) * 1e3:7.1f} ms  "
          f"iterations {sol.stats.iterations:3d}  final miss {v.final_error:.2e}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    problems = [("P1", lambda: p1_ocp(1.0)), ("cart-pole", swing_up)]
    for name, make in problems:
        for integrator, Ns in (("euler", (50, 200, 800)), ("rk4", (25, 50, 100))):
            for N in Ns:
                run(name, make, integrator, N, args.repeats)


if __name__ == "__main__":
    main()
