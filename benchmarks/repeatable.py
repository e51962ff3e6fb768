"""The cost of a repeatable sqpmethod: a fresh qpOASES instance per solve, against one kept.

`ocpkit.ocp.solvers.repeatable` gives every sqpmethod + qpOASES solve a new solver instance, so
that qpOASES starts cold and identical calls give identical results. This script solves P1
(``MultipleShooting(N)``, default guess) ``--repeats`` times with fresh instances and with
one instance kept (the old behaviour), interleaved so that machine load hits both alike, and
times `fresh_instance` alone; it reports medians, the ratio fresh / kept, and the iteration
counts each way (kept: they drift from call to call).

Run: ``python benchmarks/repeatable.py [--repeats R] [--N 8 20]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from unittest import mock  # noqa: E402

import _baselines as B  # noqa: E402
import _runners as R  # noqa: E402

from ocpkit.ocp.nlp import built as nlp_module  # noqa: E402
from ocpkit.ocp.solvers.repeatable import fresh_instance  # noqa: E402


def _timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def measure(N: int, repeats: int) -> dict:
    ocp, _, _ = R.ocpkit_problem(B.P1)
    tr = R.ocpkit_transcription("ms", N)
    nlp = ocp.build(tr, solver="sqpmethod")
    times: dict[str, list[float]] = {"fresh": [], "kept": []}
    iters: dict[str, list[int]] = {"fresh": [], "kept": []}
    kept = mock.patch.object(nlp_module, "needs_fresh_instance", lambda *a: False)
    for r in range(repeats):
        order = ("fresh", "kept") if r % 2 == 0 else ("kept", "fresh")
        for label in order:
            if label == "kept":
                with kept:
                    t, sol = _timed(lambda: ocp.solve(tr, solver="sqpmethod"))
            else:
                t, sol = _timed(lambda: ocp.solve(tr, solver="sqpmethod"))
            times[label].append(t)
            iters[label].append(sol.stats.iterations)
    inst = [_timed(lambda: fresh_instance(nlp.solver, nlp.source, nlp.options))[0]
            for _ in range(repeats)]
    return {"N": N, "fresh": statistics.median(times["fresh"]),
            "kept": statistics.median(times["kept"]), "instance": statistics.median(inst),
            "iters_fresh": iters["fresh"], "iters_kept": iters["kept"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="solves each way")
    parser.add_argument("--N", type=int, nargs="+", default=[8, 20], help="horizons")
    args = parser.parse_args()
    R.warm_up()
    for N in args.N:
        m = measure(N, args.repeats)
        print(f"P1 N={N}: solve fresh {T.fmt_time(m['fresh'])}, kept {T.fmt_time(m['kept'])}, "
              f"ratio {m['fresh'] / m['kept']:.3f}; fresh_instance alone "
              f"{T.fmt_time(m['instance'])}")
        print(f"  iterations fresh {m['iters_fresh']}")
        print(f"  iterations kept  {m['iters_kept']}")


if __name__ == "__main__":
    main()
