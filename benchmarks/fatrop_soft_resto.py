"""The cost of running fatrop without its soft restoration step (ocpkit's default).

fatrop's soft restoration step accepts a trial point without checking that it could be
evaluated; with NaN dynamics that point made fatrop spin forever, so ocpkit sets
``soft_rest_pd_error_reduction_factor = 0`` (`ocpkit.ocp.solvers.sanitize`). This script solves P1
(N = 50 and 200) and P3 (N = 50) with fatrop ``--repeats`` times with the step off (the
default) and on (fatrop's own default, 0.9999), interleaved so that machine load hits both
alike, and reports iterations, costs, median solve times and the ratio off / on.

Run: ``python benchmarks/fatrop_soft_resto.py [--repeats R]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import _baselines as B  # noqa: E402
import _runners as R  # noqa: E402

ON = {"fatrop.soft_rest_pd_error_reduction_factor": 0.9999}


def measure(problem: B.Problem, N: int, repeats: int) -> dict:
    ocp, _, _ = R.ocpkit_problem(problem)
    tr = R.ocpkit_transcription("ms", N)
    runs = {"off": None, "on": ON}
    sols = {k: ocp.solve(tr, solver="fatrop", solver_options=v) for k, v in runs.items()}
    times: dict[str, list[float]] = {"off": [], "on": []}
    for r in range(repeats):
        for label in (("off", "on") if r % 2 == 0 else ("on", "off")):
            t0 = time.perf_counter()
            ocp.solve(tr, solver="fatrop", solver_options=runs[label])
            times[label].append(time.perf_counter() - t0)
    return {k: (sols[k].success, sols[k].stats.iterations, sols[k].cost,
                statistics.median(times[k])) for k in runs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="solves each way")
    args = parser.parse_args()
    R.warm_up()
    for problem, N in ((B.P1, 50), (B.P1, 200), (B.P3, 50)):
        m = measure(problem, N, args.repeats)
        (s0, i0, c0, t0), (s1, i1, c1, t1) = m["off"], m["on"]
        print(f"{problem.name} N={N}: off: success={s0} {i0} it cost {c0:.10g} "
              f"{T.fmt_time(t0)}; on: success={s1} {i1} it cost {c1:.10g} {T.fmt_time(t1)}; "
              f"ratio off/on {t0 / t1:.3f}")


if __name__ == "__main__":
    main()
