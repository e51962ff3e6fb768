"""P1 (unicycle, alpha = 1, N = 50, Euler): ocpkit against the homework's SLSQP and plain Opti.

Everything is measured in one run, so the ratios compare like with like on a loaded machine:
medians of ``--repeats`` re-solves, build apart from solve (see ``_runners.py`` for the
definitions). SLSQP runs with BLAS pinned to one thread, its fastest setting.

Run: ``python benchmarks/unicycle.py [--repeats R] [--slsqp-repeats R] [--json]``.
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


def run(repeats: int, slsqp_repeats: int) -> tuple[list[R.Measurement], str | None]:
    """Measure every approach on P1; return the rows and why ocpkit is missing (or None)."""
    R.warm_up()
    rows = []
    missing = R.ocpkit_available()
    if missing is None:
        failures = []
        for solver in ("ipopt", "fatrop"):
            row = R.attempt(lambda: R.measure_ocpkit(B.P1, N, repeats, solver=solver))
            if isinstance(row, str):
                failures.append(f"ocpkit + {solver} failed: {row}")
            else:
                rows.append(row)
        missing = "; ".join(failures) or None
    rows.append(R.measure_baseline("plain Opti + IPOPT, MX",
                                   lambda: B.OptiIpopt(B.P1, N, expand=False), B.P1, repeats))
    rows.append(R.measure_baseline("plain Opti + IPOPT, expand",
                                   lambda: B.OptiIpopt(B.P1, N, expand=True), B.P1, repeats))
    with T.blas_threads(1):
        rows.append(R.measure_slsqp(B.P1, N, slsqp_repeats))
    return rows, missing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="re-solves per approach")
    parser.add_argument("--slsqp-repeats", type=int, default=3, help="SLSQP solves (~1 s each)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.slsqp_repeats < 1:
        parser.error("`--repeats` and `--slsqp-repeats` must be >= 1")
    blas = T.blas_report()
    rows, missing = run(args.repeats, args.slsqp_repeats)
    reference = rows[0]
    if args.json:
        print(json.dumps({
            "problem": "P1 alpha=1 N=50 euler", "blas": blas, "repeats": args.repeats,
            "reference": reference.name, "skipped": missing,
            "rows": [r.as_dict() for r in rows],
            "solve_ratio": {r.name: (r.solve / reference.solve) for r in rows},
        }, indent=2))
        return 0
    print(f"P1 unicycle, alpha = 1, N = {N}, Euler; medians of {args.repeats} re-solves "
          f"({args.slsqp_repeats} for SLSQP)")
    print(blas)
    if missing:
        print(f"skipped: {missing}; ratios are against {reference.name}")
    print(R.table(rows, reference))
    return 0


if __name__ == "__main__":
    sys.exit(main())
