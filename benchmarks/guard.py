"""The NaN guard's cost: P1 (N = 50) re-solves with the start-point guard and without it.

The guard (`ocpkit.ocp.session.guard.check_start`) evaluates the cost, the constraints and the
gradient of the Lagrangian (and for fatrop its Hessian) at the start point before every
solve. This script times, in one run and interleaved so that machine load hits both alike,
``--repeats`` cold re-solves (default guess) and warm re-solves (previous solution as
guess) with the guard on and with it replaced by a no-op, plus the guard call alone; it
reports medians and the ratio guarded / unguarded.

Run: ``python benchmarks/guard.py [--repeats R]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import time  # noqa: E402

import _baselines as B  # noqa: E402
import _runners as R  # noqa: E402

from ocpkit.ocp.session import guard  # noqa: E402

N = 50


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def measure(solver: str, repeats: int) -> list:
    ocp, _, _ = R.ocpkit_problem(B.P1)
    tr = R.ocpkit_transcription("ms", N)
    sol = ocp.solve(tr, solver=solver)
    assert sol.success, sol.message
    real = guard.check_start
    rows = []
    for label, guess in (("cold", None), ("warm", sol)):
        on, off = [], []
        for _ in range(repeats):  # interleaved: on, off, on, off, ...
            on.append(_timed(lambda: ocp.solve(tr, solver=solver, guess=guess)))
            guard.check_start = lambda *a, **k: None
            try:
                off.append(_timed(lambda: ocp.solve(tr, solver=solver, guess=guess)))
            finally:
                guard.check_start = real
        rows.append((f"{solver} {label} re-solve", T.median(on), T.median(off)))
    nlp = ocp.build(tr, solver)
    lbx, ubx, _, _ = ocp._numbers(nlp)
    w0, _ = ocp._start(nlp, None)
    pv = ocp._p_value()
    alone = [_timed(lambda: real(nlp, w0, pv, (lbx, ubx))) for _ in range(repeats)]
    rows.append((f"{solver} guard call alone", T.median(alone), None))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    rows = []
    for solver in ("ipopt", "fatrop", "sqpmethod"):
        rows.extend(measure(solver, args.repeats))
    body = [[name, T.fmt_time(on), T.fmt_time(off), T.ratio(on, off) if off else "—"]
            for name, on, off in rows]
    print(f"P1 unicycle, N = {N}, MultipleShooting; medians of {args.repeats} interleaved runs")
    print(T.format_table(["case", "guard on", "guard off", "ratio on/off"], body))


if __name__ == "__main__":
    main()
