"""Many local optima: a multi-start search lists the distinct optima of P3's plan and of P1.

P3's plan (planar quadrotor over an obstacle, free tf, N = 50, Euler, IPOPT) has many local
optima, one for each way its nodes straddle the obstacle. From ocpkit's default guess IPOPT
stops at J = 11.2648; the spec's optimum, 11.172333, is reached only from the homework's own
guess. `multistart` solves the problem from the default guess, from routings above and
below the obstacle and from seeded random perturbations of them, in worker processes, and
lists the distinct optima with their costs and how many starts reached each. P1 (the
unicycle) has two: the passages right and left of its obstacle (tf 14.6520 and 14.5959).
It prints both tables and saves a figure of each under ``out/07_local_optima/``.

Run: ``python examples/07_local_optima.py [--starts 16] [--seed 0] [--workers K] [--out DIR]``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import output_dir, parse, parser, save_figure

from ocpkit.bench.reference import P1_OBSTACLE, P3_OBSTACLE, p1_ocp, p3_ocp
from ocpkit.ocp import MultipleShooting, multistart
from ocpkit.plotting import plot_optima

SPEC_P3 = 11.172333  # the spec's P3 optimum (from the homework's guess)
BEST_KNOWN_P3 = 11.1687


def main(argv: list[str] | None = None) -> dict:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--starts", type=int, default=16, help="starts for P3 (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the starts (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: one per core)")
    args = parse(p, argv)
    out = output_dir("07_local_optima", args.out)
    transcription = MultipleShooting(N=50, integrator="euler")

    p3 = multistart(p3_ocp(), transcription, args.starts, seed=args.seed, workers=args.workers,
                    progress=False)
    print("P3 plan, from the default guess:")
    print(p3.table())
    best = p3.best.cost
    print(f"best J = {best:.6f} (spec {SPEC_P3}, best known {BEST_KNOWN_P3}; "
          f"plain solve {p3.solutions[0].cost:.6f})")
    cx, cy, r = P3_OBSTACLE
    fig = plot_optima(p3, obstacles=[(cx, cy, r)], max_optima=6,
                      title=f"P3 plan: the 6 best of {len(p3.optima)} distinct optima "
                            f"({p3.n} starts)")
    save_figure(fig, out, "p3_optima.png")

    p1 = multistart(p1_ocp(), transcription, 4, seed=args.seed, workers=args.workers,
                    progress=False)
    print("\nP1, from the default guess:")
    print(p1.table())
    cx, cy, r, robot = P1_OBSTACLE
    fig = plot_optima(p1, obstacles=[(cx, cy, r + robot)],
                      title="P1: both passages (obstacle grown by the robot's radius)")
    save_figure(fig, out, "p1_optima.png")
    print(f"\nfigures in {out}")
    return {"p3": p3, "p1": p1, "p3_best": best, "p1_tfs": [o.tf for o in p1.optima]}


if __name__ == "__main__":
    main(sys.argv[1:])
