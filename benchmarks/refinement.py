"""Mesh refinement against a uniform mesh on the hyper-sensitive problem (boundary layers).

The problem is the bench library's ``hypersensitive`` (``x' = -x + u`` from 1.5 to 1 in
``tf = 1000``, ``J = int (x^2 + u^2) / 2``, analytic optimum; `ocpkit.bench.hypersensitive`).
Radau collocation of degree 3 throughout, IPOPT.

1. Refined: ``DirectCollocation(N=10)`` with ``refine=TOL`` (default 1e-6), on a fresh
   `OCP` every repeat, so that every round's build is in the time; ``total`` is the wall
   time of the whole ``solve`` call (all rounds: builds, solves, error estimates).
2. Uniform: the smallest uniform N (multiples of ``--step``) whose relative cost error is
   at most ``--target`` (default 1e-6), found by doubling and bisection (errors fall
   monotonically with N here); then timed the same way (fresh OCP: build + solve).
3. The ratios: intervals (refined / uniform) and total time (refined / uniform), from
   medians of ``--repeats`` runs in this one run.
4. The rounds of one refined solve: N, error estimate, iterations, build time and build time
   per interval (a round's build should grow linearly in N).
5. Sampling: on ``x' = u`` (J* = tanh 1) with ``DirectCollocation(N=10)``, how far
   `Solution.x_at` between the nodes is from an accurate re-simulation of the plan's
   controls, against straight lines between the nodes.

6. With ``--swing-up``: a cart-pole swing-up refined to ``--tol`` from N = 20 by
   multiple shooting (RK4, substeps before splits; ``--with-split`` adds the split-only
   strategy within ``--split-budget`` seconds) and by collocation: final N, wall time and
   their ratios (`benchmarks/_swing_up.py`).

Run: ``python benchmarks/refinement.py [--tol 1e-6] [--target 1e-6] [--repeats 3]
[--tf 1000] [--json] [--swing-up [--with-split]]`` (about a minute, more with the
swing-up).
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)  # before numpy loads OpenBLAS (kept if the user set the variables)

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from ocpkit.bench.hypersensitive import hypersensitive_ocp, hypersensitive_optimum  # noqa: E402
from ocpkit.ocp import DirectCollocation  # noqa: E402

QUIET = {"print_time": False}


def _rel_error(cost: float, ref: float) -> float:
    return abs(cost - ref) / abs(ref)


def refined_run(tf: float, tol: float, n0: int) -> tuple[float, object]:
    """One refined solve on a fresh OCP: (wall time [s], Solution)."""
    t0 = time.perf_counter()
    sol = hypersensitive_ocp(tf).solve(DirectCollocation(N=n0, degree=3), refine=tol,
                                       solver_options=QUIET)
    return time.perf_counter() - t0, sol


def uniform_run(tf: float, N: int) -> tuple[float, object]:
    """One uniform solve on a fresh OCP (build + solve): (wall time [s], Solution)."""
    t0 = time.perf_counter()
    sol = hypersensitive_ocp(tf).solve(DirectCollocation(N=N, degree=3), solver_options=QUIET)
    return time.perf_counter() - t0, sol


def uniform_needed(tf: float, target: float, step: int, ref: float) -> tuple[int, dict[int, float]]:
    """The smallest uniform N (a multiple of `step`) with relative cost error <= `target`."""
    ocp = hypersensitive_ocp(tf)
    seen: dict[int, float] = {}

    def err(N: int) -> float:
        if N not in seen:
            sol = ocp.solve(DirectCollocation(N=N, degree=3), solver_options=QUIET)
            seen[N] = _rel_error(sol.cost, ref) if sol.success else float("inf")
        return seen[N]

    hi = step
    while err(hi) > target:
        hi *= 2
    lo = hi // 2 if hi > step else 0
    while hi - lo > step:  # invariant: err(hi) <= target < err(lo) (lo = 0: none below)
        mid = (lo + hi) // 2 // step * step
        if mid <= lo:
            break
        if err(mid) <= target:
            hi = mid
        else:
            lo = mid
    return hi, seen


def sampling_numbers() -> dict[str, float]:
    """x_at between the nodes against an accurate re-simulation (x' = u, N = 10)."""
    from ocpkit.dynamics import Model
    from ocpkit.ocp import OCP

    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: u["u"], name="lq")
    ocp = OCP(model, horizon=1.0)
    ocp.initial_state([1.0])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    sol = ocp.solve(DirectCollocation(N=10, degree=3), solver_options={"tol": 1e-12, **QUIET})
    res = sol.resimulate(refine=20)
    linear = np.interp(res.t, sol.t, sol.x[:, 0])
    return {"node_error": res.node_error,
            "x_at_error": float(np.abs(sol.x_at(res.t) - res.x).max()),
            "linear_error": float(np.abs(linear - res.x[:, 0]).max())}


def mesh_figure(tf: float, refined, path: str) -> str:
    """The README's figure: uniform N = 100 against the refined plan, both layers and all."""
    from pathlib import Path

    from ocpkit.bench.hypersensitive import hypersensitive_state
    from ocpkit.plotting import plot_mesh

    before = hypersensitive_ocp(tf).solve(DirectCollocation(N=100, degree=3), solver_options=QUIET)
    ref = hypersensitive_optimum(tf)
    fig = plot_mesh(
        {f"uniform N = 100 (cost error {_rel_error(before.cost, ref):.0e})": before,
         f"refined N = {refined.N} (cost error {_rel_error(refined.cost, ref):.0e})": refined},
        "x", exact=lambda t: hypersensitive_state(t, tf),
        xlims=[(0.0, 8.0), (0.0, tf), (tf - 8.0, tf)],
        title=f"Hyper-sensitive problem, tf = {tf:g}: mesh refinement to 1e-6")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return str(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tf", type=float, default=1000.0)
    ap.add_argument("--tol", type=float, default=1e-6, help="refinement tolerance")
    ap.add_argument("--target", type=float, default=1e-6, help="relative cost error to reach")
    ap.add_argument("--n0", type=int, default=10, help="first mesh of the refined solve")
    ap.add_argument("--step", type=int, default=100, help="resolution of the uniform N search")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--swing-up", action="store_true",
                    help="also refine a cart-pole swing-up: shooting against collocation")
    ap.add_argument("--with-split", action="store_true",
                    help="with --swing-up: also shooting='split' (within --split-budget)")
    ap.add_argument("--split-budget", type=float, default=60.0, metavar="S")
    ap.add_argument("--figure", default=None, metavar="PNG",
                    help="also draw the meshes (uniform N=100 before, refined after) to PNG")
    args = ap.parse_args()
    ref = hypersensitive_optimum(args.tf)

    refined = [refined_run(args.tf, args.tol, args.n0) for _ in range(args.repeats)]
    sol = refined[-1][1]
    refined_error = _rel_error(sol.cost, ref)
    N_uniform, searched = uniform_needed(args.tf, max(args.target, refined_error), args.step, ref)
    uniform = [uniform_run(args.tf, N_uniform) for _ in range(args.repeats)]
    usol = uniform[-1][1]
    t_ref = T.median([t for t, _ in refined])
    t_uni = T.median([t for t, _ in uniform])
    rounds = sol.stats.mesh_history
    sampling = sampling_numbers()
    out = {
        "problem": f"hypersensitive, tf = {args.tf:g}", "reference": ref, "tol": args.tol,
        "refined": {"success": bool(sol.success), "N": sol.N, "rel_error": refined_error,
                    "total_time_median": t_ref, "total_times": [t for t, _ in refined],
                    "rounds": rounds},
        "uniform": {"success": bool(usol.success), "N": N_uniform,
                    "rel_error": _rel_error(usol.cost, ref), "total_time_median": t_uni,
                    "total_times": [t for t, _ in uniform],
                    "searched": {str(k): v for k, v in sorted(searched.items())}},
        "interval_ratio": sol.N / N_uniform, "time_ratio": t_ref / t_uni,
        "sampling": sampling, "blas": T.blas_report(),
    }
    if args.figure:
        out["figure"] = mesh_figure(args.tf, sol, args.figure)
    if args.swing_up:
        from _swing_up import swing_up_section

        out["swing_up"] = swing_up_section(args.tol, 20, args.repeats, args.with_split,
                                           args.split_budget)
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print(f"hyper-sensitive problem, tf = {args.tf:g}, J* = {ref:.12g} (analytic); "
          f"Radau degree 3, IPOPT; medians of {args.repeats} runs; {T.blas_report()}")
    print(T.format_table(
        ["mesh", "N", "rel. cost error", "total time (builds included)", "ratio"],
        [[f"refined from N={args.n0}, tol {args.tol:g}", sol.N, f"{refined_error:.2e}",
          T.fmt_time(t_ref), T.ratio(t_ref, t_uni)],
         [f"uniform, smallest N for error <= {max(args.target, refined_error):.1e}", N_uniform,
          f"{out['uniform']['rel_error']:.2e}", T.fmt_time(t_uni), "1x"]]))
    print(f"intervals: refined / uniform = {sol.N}/{N_uniform} = {sol.N / N_uniform:.3f} "
          f"(target <= 0.2); time ratio {t_ref / t_uni:.3f} (target < 1)")
    print("\nrounds of the last refined solve:")
    print(T.format_table(
        ["round", "N", "max rel. state error", "iterations", "build", "build / N", "solve",
         "estimate"],
        [[r["round"], r["N"], f"{r['max_error']:.2e}", r["iterations"], T.fmt_time(r["build_time"]),
          f"{1e6 * r['build_time'] / r['N']:.0f} µs", T.fmt_time(r["solve_time"]),
          T.fmt_time(r["estimate_time"])] for r in rounds]))
    later = [r for r in rounds[1:] if r["build_time"] > 0]
    if len(later) >= 2:
        slope = T.loglog_slope([r["N"] for r in later], [r["build_time"] for r in later])
        print(f"build time ~ N^{slope:.2f} over rounds 2..{len(rounds)}")
    print(f"\nsampling (x' = u, DirectCollocation(N=10)): x_at vs accurate re-simulation "
          f"{sampling['x_at_error']:.1e} between the nodes ({sampling['node_error']:.1e} at the "
          f"nodes); straight lines between the nodes {sampling['linear_error']:.1e}")
    if args.swing_up:
        from _swing_up import print_section

        print_section(out["swing_up"], args.tol, 20, args.repeats, T.fmt_time)


if __name__ == "__main__":
    main()
