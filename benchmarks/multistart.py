"""Multi-start search (issue 25): P3's best from no guess, P1's passages, throughput on 1 and
2 local workers, and the same optima on a Dask LocalCluster.

- P3 plan (N = 50, Euler, IPOPT) from ocpkit's default guess: the best of ``--starts``
  starts against the spec's optimum 11.172333 (target: at most that) and the best known
  11.1687;
- P1 from its default guess: both passages (tf 14.6520 and 14.5959) among the optima;
- throughput: the same ``--throughput-starts`` P3 starts on 1 and on 2 local worker
  processes, median wall time of ``--repeats`` runs each in this run, ratio 1 / 2 workers
  (target: >= 1.8x; it needs two idle cores: on a loaded machine it says how loaded), and
  each worker's busy fraction (its seconds in solves over the search's wall time, median
  over the repeats), which shows idle tails and start-up without depending on the load as
  much as the wall times do;
- Dask: the P3 search on a ``distributed.LocalCluster`` (2 worker processes) against the
  local one with the same seed: the same optima (costs and the starts that reached them).

Run: ``python benchmarks/multistart.py [--starts 32] [--throughput-starts 64] [--repeats 3]
[--no-dask] [--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)  # before numpy loads OpenBLAS (kept if the user set the variables)

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from ocpkit.bench.reference import p1_ocp, p3_ocp  # noqa: E402
from ocpkit.ocp import MultipleShooting, multistart  # noqa: E402

SPEC_P3, BEST_KNOWN_P3 = 11.172333, 11.1687
P1_PASSAGES = (14.5959, 14.6520)
TR = MultipleShooting(N=50, integrator="euler")


_BURN = """
import time
from ocpkit.bench.reference import p3_ocp
from ocpkit.ocp import MultipleShooting
ocp, tr = p3_ocp(), MultipleShooting(N=50, integrator="euler")
ocp.solve(tr, jit=False)
t0 = time.perf_counter()
for _ in range({n}):
    ocp.solve(tr, jit=False)
print(time.perf_counter() - t0)
"""


def _solve_rates(processes: int, n: int) -> list[float]:
    """Solves per second of each of `processes` independent processes run at once, each
    re-solving P3 `n` times.
    """
    env = dict(os.environ, OCPKIT_JIT="off")
    procs = [subprocess.Popen([sys.executable, "-c", _BURN.format(n=n)], env=env,
                              stdout=subprocess.PIPE, text=True) for _ in range(processes)]
    return [n / float(p.communicate()[0].strip().splitlines()[-1]) for p in procs]


def ceiling(repeats: int, n: int = 40) -> float:
    """The machine's throughput of two independent processes over one (median of `repeats`)."""
    ratios = []
    for _ in range(repeats):
        one = sum(_solve_rates(1, n))
        ratios.append(sum(_solve_rates(2, n)) / one)
    return T.median(ratios)


def _optima(ms) -> list[tuple[float, tuple[int, ...]]]:
    return [(round(o.cost, 8), o.starts) for o in ms.optima]


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--starts", type=int, default=32)
    p.add_argument("--throughput-starts", type=int, default=64)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-dask", action="store_true")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    out: dict = {"cpu_count": os.cpu_count(), "load_avg": os.getloadavg()}

    p3 = multistart(p3_ocp(), TR, args.starts, seed=args.seed, progress=False)
    out["p3"] = {"starts": p3.n, "best": p3.best.cost, "plain_solve": p3.solutions[0].cost,
                 "optima": len(p3.optima), "failures": len(p3.failures),
                 "target_met": p3.best.cost <= SPEC_P3 + 1e-6, "wall_s": p3.wall_time}
    p1 = multistart(p1_ocp(), TR, 8, seed=args.seed, progress=False)
    tfs = sorted(round(o.tf, 4) for o in p1.optima)
    out["p1"] = {"starts": p1.n, "optima_tf": tfs,
                 "both_passages": all(
                     any(abs(tf - ref) < 1e-4 for tf in tfs) for ref in P1_PASSAGES)}

    walls: dict[int, list[float]] = {1: [], 2: []}
    busy: dict[int, list[tuple[float, ...]]] = {1: [], 2: []}
    for _ in range(args.repeats):
        for workers in (1, 2):
            t0 = time.perf_counter()
            ms = multistart(p3_ocp(), TR, args.throughput_starts, seed=args.seed,
                            workers=workers, progress=False)
            walls[workers].append(time.perf_counter() - t0)
            busy[workers].append(ms.busy_fraction)
    m1, m2 = T.median(walls[1]), T.median(walls[2])
    fractions = {str(k): [T.median([b[w] for b in v]) for w in range(k)] for k, v in busy.items()}
    out["throughput"] = {"starts": args.throughput_starts, "repeats": args.repeats,
                         "wall_1_worker_s": m1, "wall_2_workers_s": m2, "speedup": m1 / m2,
                         "starts_per_s_1": args.throughput_starts / m1,
                         "starts_per_s_2": args.throughput_starts / m2,
                         "busy_fraction": fractions,
                         "walls": {str(k): v for k, v in walls.items()}}

    out["throughput"]["machine_ceiling"] = ceiling(args.repeats)

    if not args.no_dask:
        import distributed

        local = multistart(p3_ocp(), TR, args.starts, seed=args.seed, workers=2, progress=False)
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster:
            on_dask = multistart(p3_ocp(), TR, args.starts, seed=args.seed,
                                 scheduler=cluster.scheduler_address, progress=False)
        out["dask"] = {"same_optima": _optima(local) == _optima(on_dask),
                       "optima": len(on_dask.optima), "wall_s": on_dask.wall_time,
                       "local_wall_s": local.wall_time}

    if args.json:
        print(json.dumps(out, default=float))
        return out
    print(f"machine: {out['cpu_count']} cores, load average {out['load_avg'][0]:.1f}")
    r = out["p3"]
    print(f"P3 from no guess, {r['starts']} starts: best J = {r['best']:.6f} (target <= {SPEC_P3}: "
          f"{'met' if r['target_met'] else 'NOT met'}; best known {BEST_KNOWN_P3}; plain solve "
          f"{r['plain_solve']:.6f}); {r['optima']} distinct optima, {r['failures']} failed, "
          f"{r['wall_s']:.1f} s")
    r = out["p1"]
    print(f"P1, {r['starts']} starts: optima tf {r['optima_tf']} "
          f"(both passages: {'yes' if r['both_passages'] else 'NO'})")
    r = out["throughput"]
    print(f"throughput, {r['starts']} P3 starts, median of {r['repeats']}: 1 worker "
          f"{r['wall_1_worker_s']:.2f} s ({r['starts_per_s_1']:.1f}/s), 2 workers "
          f"{r['wall_2_workers_s']:.2f} s ({r['starts_per_s_2']:.1f}/s): {r['speedup']:.2f}x "
          f"(target >= 1.8x)")
    print(f"this machine's ceiling: two independent P3 solve loops at once give "
          f"{r['machine_ceiling']:.2f}x one loop's throughput (median of {r['repeats']})")
    busy_1, busy_2 = r["busy_fraction"]["1"], r["busy_fraction"]["2"]
    print(f"busy fraction (time in solves / wall, median): 1 worker {busy_1[0]:.2f}, 2 workers "
          + " and ".join(f"{b:.2f}" for b in busy_2))
    if "dask" in out:
        r = out["dask"]
        print(f"Dask LocalCluster (2 workers): {r['optima']} optima, same as local: "
              f"{'yes' if r['same_optima'] else 'NO'} "
              f"({r['wall_s']:.1f} s, local {r['local_wall_s']:.1f} s)")
    return out


if __name__ == "__main__":
    main()
