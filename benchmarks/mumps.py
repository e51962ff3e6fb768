"""IPOPT's MUMPS settings on the bench library and P1 at a larger N, in one run.

Each setting is IPOPT with ocpkit's other defaults and the MUMPS options of the row (the
user's override path: ``solver_options={"ipopt.mumps_...": ...}``); every problem is solved
from its default start, once to build and `--repeats` times timed. Reported per setting:
the geometric mean over the problems of its median solve time against ocpkit's defaults
(`ocpkit.ocp.solvers.ipopt.MUMPS_DEFAULTS`) in the same run, the worst problem's ratio,
and how many problems changed their iterations or optimum (by more than 1e-8 relative).

Run: ``python benchmarks/mumps.py [--repeats 5] [--quick]``
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402

from ocpkit.bench import get_problem, make_transcription, parse_method, problems  # noqa: E402
from ocpkit.bench.reference import p1_ocp  # noqa: E402
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting  # noqa: E402
from ocpkit.ocp.solvers.ipopt import MUMPS_DEFAULTS  # noqa: E402

#: name -> MUMPS options over ocpkit's defaults (IPOPT's own defaults: pivot order 7,
#: scaling 77, permuting scaling 7; mem_percent 1000).
SETTINGS = {
    "ocpkit defaults": {},
    "IPOPT's defaults": {"mumps_pivot_order": 7, "mumps_scaling": 77,
                         "mumps_permuting_scaling": 7},
    "AMD (0)": {"mumps_pivot_order": 0},
    "AMF (2)": {"mumps_pivot_order": 2},
    "METIS (5)": {"mumps_pivot_order": 5},
    "scaling 77 (auto)": {"mumps_scaling": 77},
    "mem_percent 100": {"mumps_mem_percent": 100},
    "pivtol 1e-4": {"mumps_pivtol": 1e-4},
}


def cases(quick: bool) -> list[tuple[str, OCP, object, object]]:
    out = []
    names = ["p1-alpha1", "p3-plan", "bryson-denham", "brachistochrone", "dae-index1"] \
        if quick else list(problems())
    for method in ("ms-rk4", "dc-radau3"):
        spec = {**parse_method(method), "N": 50}
        for name in names:
            p = get_problem(name)
            ocp = p.build()
            if isinstance(ocp, OCP):
                out.append((f"{name} {method}", ocp, make_transcription(spec),
                            p.initial_guess(spec)))
    out.append(("P1 ms N=400", p1_ocp(1.0), MultipleShooting(N=400), None))
    out.append(("P1 dc N=400", p1_ocp(1.0), DirectCollocation(N=400), None))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="five library problems and P1")
    args = ap.parse_args(argv)
    print(T.blas_report())
    print(f"ocpkit's MUMPS defaults: {MUMPS_DEFAULTS}")
    results: dict[str, dict[str, tuple[float, int, float]]] = {s: {} for s in SETTINGS}
    for name, ocp, tr, guess in cases(args.quick):
        for setting, extra in SETTINGS.items():
            opts = {f"ipopt.{k}": v for k, v in extra.items()} or None
            ocp.solve(tr, solver="ipopt", solver_options=opts, guess=guess)
            times, sol = T.repeat(lambda: ocp.solve(tr, solver="ipopt", solver_options=opts,
                                                    guess=guess), args.repeats)
            results[setting][name] = (T.median(times), sol.stats.iterations, sol.cost)
        print(f"  {name}: " + ", ".join(f"{s} {1e3 * results[s][name][0]:.1f} ms"
                                        for s in SETTINGS), flush=True)
    base = results["ocpkit defaults"]
    rows = []
    for setting, res in results.items():
        ratios = [res[n][0] / base[n][0] for n in base]
        geo = math.exp(sum(math.log(r) for r in ratios) / len(ratios))
        worst = max(zip(ratios, base), key=lambda t: t[0])
        changed = sum(res[n][1] != base[n][1]
                      or abs(res[n][2] - base[n][2]) > 1e-8 * max(1.0, abs(base[n][2]))
                      for n in base)
        rows.append([setting, f"{geo:.3f}", f"{worst[0]:.2f} ({worst[1]})", changed])
    print(T.format_table(["setting", "geomean time / defaults", "worst (problem)",
                          "iterations or optimum changed"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
