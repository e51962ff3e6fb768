"""Where fatrop's cost per iteration grows faster than N: its own linear algebra against
CasADi's function evaluations, and those against their working set.

For P1 (alpha = 1, MultipleShooting Euler, stage-wise, ocpkit's default fatrop options) at
each N it solves from ocpkit's default guess, re-solves ``--repeats`` times and reports per
iteration (the fastest re-solve): fatrop's own timers (``compute_sd``: the search direction,
its Riccati factorization and solve; ``eval_hess``, ``eval_jac``, ``eval_cv``, ``eval_grad``,
``eval_obj``: CasADi's functions as fatrop calls them) and the rest of the solve; ``CPU per
iteration`` is the CPU time of a whole solve, the process's and its forked child's (less
sensitive than wall time to other processes on a shared machine, not to their use of the
caches; ``os.times`` counts in clock ticks, 10 ms). Then it
times one call of each of the solver's NLP functions alone (fastest of 7 x 20 calls) with
its instruction count and work vector (``sz_w``, doubles): the time per instruction shows
whether a function slows down per operation as N grows (its data leaving the caches).

The growth exponents are least-squares slopes of log(time) against log(N).

What it showed (CasADi 3.8.2, 2-core machine): ``nlp_jac_g`` and ``nlp_hess_l`` are built by
CasADi with two outputs each, ``(g, jac_g)`` and ``(grad_L, hess_L)``, in one SX function
sorted output after output: every constraint is evaluated before the first Jacobian entry,
so about ten values per stage stay live (``sz_w`` ~ 11 N: 17,612 doubles at N = 1600, against
9 for the Jacobian alone), and their time per instruction grows with N (3.7 ns at N = 100,
10.7 ns at N = 1600) while ``nlp_g``'s (``sz_w`` 11) does not. fatrop's own
``compute_sd`` grows too. Neither is in ocpkit's code: the functions are made by CasADi's
fatrop interface, which takes no derivative functions from its caller. And every fatrop
solve runs in a forked child (`ocpkit.ocp.solvers.watchdog`): the fork of a process that
holds the built NLP costs more as N grows (an empty watched call: 8 ms at N = 100, 18 ms at
400, 51 ms at 1600, the process's resident size 64, 80 and 146 MiB), and the child's writes
into memory shared with the parent fault page by page; at N = 100 the watchdog was about
half of a fatrop solve (0.84 ms an iteration without it, 4.4 ms with it, one run).

Run: ``python benchmarks/fatrop_iteration.py [--quick] [--N 100 400 1600] [--repeats 3]
[--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from ocpkit.bench.reference import p1_ocp  # noqa: E402
from ocpkit.ocp import MultipleShooting  # noqa: E402
from ocpkit.ocp.nlp.built import NLP  # noqa: E402
from ocpkit.ocp.solvers.watchdog import guarded_call  # noqa: E402

TIMERS = ("compute_sd_time", "eval_hess_time", "eval_jac_time", "eval_cv_time",
          "eval_grad_time", "eval_obj_time")
FUNCTIONS = ("nlp_hess_l", "nlp_jac_g", "nlp_g", "nlp_grad_f", "nlp_f")


def _cpu() -> float:
    """CPU seconds of this process and its waited-for children (the watchdog's forks)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _call_time(fn, seed: int = 0) -> float:
    """Seconds of one call of `fn` on fixed inputs (fastest of 7 rounds of 20 calls)."""
    rng = np.random.default_rng(seed)
    ins = [np.ascontiguousarray(rng.uniform(0.5, 1.5, fn.nnz_in(i))) for i in range(fn.n_in())]
    outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
    buf, trigger = fn.buffer()
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))
    for i, o in enumerate(outs):
        buf.set_res(i, memoryview(o))
    best = float("inf")
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(20):
            trigger()
        best = min(best, (time.perf_counter() - t0) / 20)
    return best


def measure(N: int, repeats: int) -> dict:
    """Per-iteration times and per-function call times of P1 on fatrop at `N`."""
    captured: dict = {}
    original = NLP.call

    def call(self, *args, **kwargs):  # keep the solver's statistics of each solve
        res, stats = original(self, *args, **kwargs)
        captured["stats"] = stats
        return res, stats

    NLP.call = call  # type: ignore[method-assign]
    try:
        ocp = p1_ocp(1.0)
        tr = MultipleShooting(N=N, integrator="euler")
        ocp.solve(tr, solver="fatrop")
        best, cpu = None, float("inf")
        for _ in range(repeats):
            c0 = _cpu()
            sol = ocp.solve(tr, solver="fatrop")
            cpu = min(cpu, _cpu() - c0)
            if best is None or sol.stats.solve_time < best[0]:
                best = (sol.stats.solve_time, sol.stats.iterations, captured["stats"])
    finally:
        NLP.call = original  # type: ignore[method-assign]
    assert best is not None  # repeats >= 1
    solve, iterations, stats = best
    timers = {k[:-5]: float(stats["fatrop"][k]) / iterations for k in TIMERS}
    out = {"N": N, "iterations": iterations, "solve per iteration": solve / iterations,
           "CPU per iteration": cpu / iterations,
           **timers, "rest": solve / iterations - sum(timers.values())}
    solver = ocp.build(tr, solver="fatrop").solver
    functions = {}
    for name in FUNCTIONS:
        fn = solver.get_function(name)
        t = _call_time(fn)
        functions[name] = {"call": t, "instructions": int(fn.n_instructions()),
                           "sz_w": int(fn.sz_w()),
                           "ns_per_instruction": t / max(fn.n_instructions(), 1) * 1e9}
    out["functions"] = functions
    forks = []
    for _ in range(5):  # the watchdog's fork, pipe and wait around an empty call
        t0 = time.perf_counter()
        guarded_call(lambda: None, 30.0)
        forks.append(time.perf_counter() - t0)
    out["watchdog per solve"] = float(np.median(forks))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, nargs="+", default=None,
                    help="horizons (default 100 200 400 800 1600; --quick: 100 400 1600)")
    ap.add_argument("--repeats", type=int, default=None, help="re-solves (default 3; quick 2)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.N is None:
        args.N = [100, 400, 1600] if args.quick else [100, 200, 400, 800, 1600]
    if args.repeats is None:
        args.repeats = 2 if args.quick else 3
    if args.repeats < 1 or len(set(args.N)) < 2:
        ap.error("`--repeats` must be >= 1 and `--N` must hold at least two horizons")
    rows = [measure(N, args.repeats) for N in args.N]
    parts = ["solve per iteration", "CPU per iteration", *[k[:-5] for k in TIMERS], "rest"]
    ns = [r["N"] for r in rows]
    slopes = {k: T.loglog_slope(ns, [max(r[k], 1e-9) for r in rows]) for k in parts}
    fslopes = {f: T.loglog_slope(ns, [r["functions"][f]["call"] for r in rows])
               for f in FUNCTIONS}
    if args.json:
        print(json.dumps({"rows": rows, "exponents": slopes, "function_exponents": fslopes}))
        return
    print(f"P1 MultipleShooting(Euler) on fatrop, per iteration (fastest of {args.repeats} "
          f"re-solves); {T.blas_report()}")
    print(T.format_table(
        ["per iteration"] + [f"N = {N}" for N in ns] + ["exponent"],
        [[k] + [T.fmt_time(r[k]) for r in rows] + [f"{slopes[k]:.2f}"] for k in parts]
        + [["iterations"] + [str(r["iterations"]) for r in rows] + [""]]))
    print("\nThe watchdog around each fatrop solve (fork, pipe, wait; in `rest`): "
          + ", ".join(f"N = {r['N']}: {T.fmt_time(r['watchdog per solve'])}" for r in rows))
    print("\nOne call of each NLP function alone: time, ns per instruction, work vector sz_w")
    print(T.format_table(
        ["function"] + [f"N = {N}" for N in ns] + ["exponent"],
        [[f] + [f"{T.fmt_time(r['functions'][f]['call'])} "
                f"({r['functions'][f]['ns_per_instruction']:.1f} ns, "
                f"sz_w {r['functions'][f]['sz_w']})" for r in rows]
         + [f"{fslopes[f]:.2f}"] for f in FUNCTIONS]))


if __name__ == "__main__":
    main()
