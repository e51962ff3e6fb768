"""Reference problem P1: a unicycle's minimum-effort, free-final-time path around an obstacle.

For alpha in {0.1, 1, 10} it solves P1 (N = 50, forward Euler, multiple shooting, IPOPT)
twice, from a guess bent to pass the obstacle on the right (south-east) and from one bent to
pass it on the left (north-west): the two local optima of the spec. It prints a table and
saves one figure per alpha. The published table of the homework is the right passage.

The problem statement is `ocpkit.bench.reference.p1_ocp` (about ten lines of the OCP API,
as in the README); the guesses are `p1_guess("right" | "left")`.

Run: ``python examples/03_unicycle_obstacle.py [--out DIR]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import output_dir, parse, parser, save_figure  # noqa: E402

from ocpkit.bench.reference import P1_OBSTACLE, p1_guess, p1_ocp  # noqa: E402
from ocpkit.ocp import MultipleShooting  # noqa: E402
from ocpkit.ocp.solution.verdict import verdict  # noqa: E402
from ocpkit.plotting import plot_controls, plot_plan_paths  # noqa: E402

CENTRE, RADIUS, ROBOT = P1_OBSTACLE[:2], P1_OBSTACLE[2], P1_OBSTACLE[3]
ALPHAS = (0.1, 1.0, 10.0)
# The spec's re-computed optima (N = 50, Euler): alpha -> (right tf, J, left tf, J).
SPEC = {0.1: (25.0455, 5.00910, 24.9656, 4.99312), 1.0: (14.6520, 19.07290, 14.5959, 18.96773),
        10.0: (14.4681, 149.59935, 14.4128, 148.99690)}


def clearance(sol) -> float:
    """Smallest distance between robot boundary and obstacle boundary over the nodes."""
    d = np.hypot(sol.state("x") - CENTRE[0], sol.state("y") - CENTRE[1])
    return float(d.min() - RADIUS - ROBOT)


def main(argv: list[str] | None = None) -> dict:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--N", type=int, default=50)
    args = parse(p, argv)
    out = output_dir("03_unicycle_obstacle", args.out)
    transcription = MultipleShooting(N=args.N, integrator="euler")
    rows, results = [], {}
    header = (f"{'alpha':>6} {'side':>6} {'tf [s]':>9} {'J':>10} {'spec tf':>8} {'max|om|':>8} "
              f"{'v range':>13} {'clear.':>8} {'iter':>5} {'solve ms':>9}  re-simulation")
    print(header)
    print("-" * len(header))
    for alpha in ALPHAS:
        ocp = p1_ocp(alpha)
        plans = {}
        for side in ("right", "left"):
            sol = ocp.solve(transcription, guess=p1_guess(side))
            sol.raise_for_status()
            v, om = sol.control("v"), sol.control("om")
            spec_tf = SPEC[alpha][0 if side == "right" else 2]
            v_ = verdict(sol)  # the plan's controls integrated accurately (CVODES)
            row = dict(alpha=alpha, side=side, tf=sol.tf, cost=sol.cost, spec_tf=spec_tf,
                       max_abs_om=float(np.abs(om).max()), v_min=float(v.min()),
                       v_max=float(v.max()), clearance=clearance(sol),
                       iterations=sol.stats.iterations, solve_ms=1e3 * sol.stats.solve_time,
                       accurate=v_.accurate, resim_final_error=v_.final_error,
                       resim_path_violation=v_.path_violation)
            rows.append(row)
            results[(alpha, side)] = sol
            plans[f"{side} passage, tf = {sol.tf:.4f} s, J = {sol.cost:.4f}"] = sol
            print(f"{alpha:>6} {side:>6} {sol.tf:>9.4f} {sol.cost:>10.5f} {spec_tf:>8.4f} "
                  f"{row['max_abs_om']:>8.3f} {row['v_min']:>6.3f}-{row['v_max']:<6.3f} "
                  f"{row['clearance']:>+8.1e} {row['iterations']:>5d} {row['solve_ms']:>9.2f}  "
                  f"{'accurate' if v_.accurate else 'INACCURATE'}: misses the goal by "
                  f"{v_.final_error:.3f}, "
                  + (f"cuts {v_.path_violation:.3f} into the obstacle"
                     if v_.path_relative > v_.path_tol else "clears the obstacle"))
        fig = plot_plan_paths(plans, heading="th", obstacles=[(*CENTRE, RADIUS)], footprint=ROBOT,
                              title=f"P1, alpha = {alpha}: both local optima")
        save_figure(fig, out, f"p1_alpha{alpha:g}_paths.png")
        right = results[(alpha, "right")]
        fig = plot_controls(right.t, right.u, right.control_names,
                            bounds={"v": (0.01, 0.5), "om": (-1.0, 1.0)},
                            title=f"P1, alpha = {alpha}: controls of the right passage")
        save_figure(fig, out, f"p1_alpha{alpha:g}_controls.png")
    print("\nThe homework's published table (tf 25.06 / 14.65 / 14.47) is the right (south-east)"
          " passage;\nforward Euler makes the left passage slightly cheaper. Re-simulated "
          "accurately, these Euler N = 50 plans\nmiss the goal, and "
          "the left passages cut into the obstacle between nodes (last column): for an "
          "accurate plan use\nDirectCollocation or `refine=` "
          "(README, \"Accuracy on demand\").")
    print(f"figures saved in {out}")
    return {"rows": rows, "out": str(out)}


if __name__ == "__main__":
    main(sys.argv[1:])
