"""P1 and the P3 plan, N = 50, Euler: ocpkit against plain Opti, Opti + fatrop, rockit, SLSQP.

One run, one table per problem: build and solve medians (definitions in ``_runners.py``) and
ratios to ocpkit's first row (or to the first baseline while ocpkit is missing). rockit is
optional (``pip install rockit-meco``); a missing one is skipped with a message. SLSQP runs
with BLAS pinned to one thread; on P3 it takes a few seconds a solve.

Run: ``python benchmarks/peers.py [--problems P1 P3] [--repeats R] [--skip-slsqp] [--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)  # before numpy loads OpenBLAS (kept if the user set the variables)

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402

import _baselines as B  # noqa: E402
import _runners as R  # noqa: E402

N = 50
PROBLEMS = {"P1": B.P1, "P3": B.P3}


def _ocpkit_rows(problem: B.Problem, repeats: int, skipped: list[str]) -> list[R.Measurement]:
    missing = R.ocpkit_available()
    if missing is not None:
        skipped.append(f"ocpkit: {missing}")
        return []
    rows = []
    for solver in ("ipopt", "fatrop"):
        row = R.attempt(lambda: R.measure_ocpkit(problem, N, repeats, solver=solver))
        if isinstance(row, str):
            skipped.append(f"ocpkit + {solver}: {row}")
        else:
            rows.append(row)
    return rows


def run(problem: B.Problem, repeats: int, slsqp_repeats: int,
        skip_slsqp: bool) -> tuple[list[R.Measurement], list[str]]:
    """Measure every approach on ``problem``; return the rows and what was skipped, and why."""
    skipped: list[str] = []
    rows = _ocpkit_rows(problem, repeats, skipped)
    cases = [
        ("plain Opti + IPOPT, MX", lambda: B.OptiIpopt(problem, N, expand=False)),
        ("plain Opti + IPOPT, expand", lambda: B.OptiIpopt(problem, N, expand=True)),
        ("plain Opti + fatrop, stage-wise", lambda: B.OptiFatrop(problem, N)),
    ]
    for name, make in cases:
        rows.append(R.measure_baseline(name, make, problem, repeats))
    rows.append(R.measure_opti_function(problem, N, repeats))
    if B.rockit_available():
        # rockit's re-solve goes through Opti again: a few repeats are enough
        rows.append(R.measure_baseline("rockit MultipleShooting(expl_euler), expand",
                                       lambda: B.Rockit(problem, N), problem,
                                       max(1, min(repeats, 5))))
    else:
        skipped.append("rockit: not installed (pip install rockit-meco)")
    if skip_slsqp:
        skipped.append("SLSQP: --skip-slsqp")
    else:
        with T.blas_threads(1):
            rows.append(R.measure_slsqp(problem, N, slsqp_repeats))
    return rows, skipped


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", nargs="+", choices=sorted(PROBLEMS), default=["P1", "P3"])
    parser.add_argument("--repeats", type=int, default=15, help="re-solves per approach")
    parser.add_argument("--slsqp-repeats", type=int, default=1, help="SLSQP solves")
    parser.add_argument("--skip-slsqp", action="store_true", help="leave SLSQP out")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.slsqp_repeats < 1:
        parser.error("`--repeats` and `--slsqp-repeats` must be >= 1")
    blas = T.blas_report()
    R.warm_up()
    report: dict = {"N": N, "blas": blas, "repeats": args.repeats, "problems": {}}
    for key in args.problems:
        problem = PROBLEMS[key]
        rows, skipped = run(problem, args.repeats, args.slsqp_repeats, args.skip_slsqp)
        reference = rows[0]
        report["problems"][key] = {
            "reference": reference.name, "skipped": skipped,
            "rows": [r.as_dict() for r in rows],
        }
        if not args.json:
            print(f"\n{problem.name}, N = {N}, Euler; medians of {args.repeats} re-solves; "
                  f"ratios to {reference.name}")
            print(R.table(rows, reference))
            for line in skipped:
                print(f"  skipped {line}")
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"\n{blas}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
