"""How solve time and memory grow with N on P1 (alpha = 1): N = 25, 50, 100, ..., 3200.

Each (series, N) runs in its own subprocess, so that its peak resident memory is its own:
``peak RSS`` is the process's high-water mark (``VmHWM``) minus its resident size after the
imports, i.e. everything the build and the solves allocated, C++ (CasADi, IPOPT, fatrop)
included. ``--tracemalloc`` adds the Python-heap peak of a second build + solve (tracemalloc
sees only Python allocations, not CasADi's). Times are medians of ``--repeats`` re-solves
(one re-solve when a solve takes over 2 s), from the default guess (ocpkit: its own default
guess; baselines: the straight line). Series: ocpkit MultipleShooting (Euler) and
DirectCollocation (when ocpkit has it) on IPOPT and fatrop; ``--baselines`` adds plain Opti
+ IPOPT (expand) and plain Opti + fatrop.

A shared machine has slow phases that last minutes and bend a fit: ``--rounds K`` runs the
whole sweep K times, one round after the other, and keeps each point's fastest round (its
solve times in every round are kept as ``solve_rounds``).

The fitted growth exponent is the least-squares slope of log(solve time) against log(N)
over the successful points with N >= 100; "per iteration" divides by IPOPT's/fatrop's
iteration count first. A log-log figure and the raw numbers go to ``--out``
(default ``$OCPKIT_OUT/scaling`` or ``out/scaling``).

``--auto`` adds fatrop with CasADi's structure detection (``structure_detection = "auto"``)
beside the structure ocpkit gives it; ``--quick`` runs N = 100 ... 800 with one re-solve.

Run: ``python benchmarks/scaling.py [--quick] [--max-N 3200] [--repeats 3] [--rounds 1]
[--baselines] [--auto] [--series ...] [--json]``.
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
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

N_VALUES = (25, 50, 100, 200, 400, 800, 1600, 3200)
OCPKIT_SERIES = ("ocpkit ms ipopt", "ocpkit ms fatrop", "ocpkit dc ipopt", "ocpkit dc fatrop")
#: fatrop with CasADi's structure detection instead of the structure ocpkit gives it.
AUTO_SERIES = ("ocpkit ms fatrop auto", "ocpkit dc fatrop auto")
QUICK_N = (100, 200, 400, 800)
BASELINE_SERIES = ("opti ipopt expand", "opti fatrop")
EXTRA_SERIES = ("ocpkit ms sqp_hpipm",)  # only when named in --series
# series -> (who, transcription or Opti layout, solver)
_SERIES = {
    "ocpkit ms ipopt": ("ocpkit", "ms", "ipopt"), "ocpkit ms fatrop": ("ocpkit", "ms", "fatrop"),
    "ocpkit dc ipopt": ("ocpkit", "dc", "ipopt"), "ocpkit dc fatrop": ("ocpkit", "dc", "fatrop"),
    "ocpkit ms fatrop auto": ("ocpkit", "ms", "fatrop"),
    "ocpkit dc fatrop auto": ("ocpkit", "dc", "fatrop"),
    "ocpkit ms sqp_hpipm": ("ocpkit", "ms", "sqp_hpipm"),
    "opti ipopt expand": ("opti", "matrix", "ipopt"),
    "opti fatrop": ("opti", "stagewise", "fatrop"),
}


def _mem_kib(field: str) -> float | None:
    """A ``/proc/self/status`` field in KiB (Linux), or None."""
    try:
        with open("/proc/self/status", encoding="utf-8") as status:
            for line in status:
                if line.startswith(field + ":"):
                    return float(line.split()[1])
    except OSError:
        return None
    return None


def _peak_kib() -> float:
    value = _mem_kib("VmHWM")
    if value is None:
        import resource

        value = float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)  # KiB on Linux
    return value


def _solver_for(series: str, N: int):
    """A zero-argument callable that solves the series' problem, and a result reader."""
    import _baselines as B
    import _runners as R

    who, kind, solver = _SERIES[series]
    if who == "ocpkit":
        ocp, _, _ = R.ocpkit_problem(B.P1)
        tr = R.ocpkit_transcription(kind, N)

        options = {"structure_detection": "auto"} if series in AUTO_SERIES else None

        def solve():
            return ocp.solve(tr, solver=solver, solver_options=options)

        def read(sol):
            return (sol.stats.build_time, sol.stats.iterations, float(sol.tf),
                    bool(sol.success))
        return solve, read
    baseline = (B.OptiIpopt(B.P1, N, expand=True) if solver == "ipopt"
                else B.OptiFatrop(B.P1, N))

    def read_baseline(raw):
        r = baseline.extract(raw)
        return None, r.iterations, r.tf, r.success
    return baseline.solve_raw, read_baseline


def child(series: str, N: int, repeats: int, trace: bool) -> dict:
    """Measure one (series, N) in this process; the subprocess entry point."""
    import _runners as R

    R.warm_up()
    rss0 = _mem_kib("VmRSS") or _peak_kib()
    start = time.perf_counter()
    solve, read = _solver_for(series, N)
    first_result = solve()
    first = time.perf_counter() - start
    times, result = T.repeat(solve, repeats if first < 2.0 else 1)
    build = read(first_result)[0]  # ocpkit reports its build on the first solve
    _, iterations, tf, success = read(result)
    if build is None:
        build = max(first - T.median(times), 0.0)
    out = {"series": series, "N": N, "build": build, "first": first,
           "solve": T.median(times), "iterations": iterations, "tf": tf, "success": success,
           "first_success": read(first_result)[3],
           "peak_rss_mib": (_peak_kib() - rss0) / 1024.0, "tracemalloc_peak_mib": None}
    if trace:
        tracemalloc.start()
        solve_again, _ = _solver_for(series, N)
        solve_again()
        out["tracemalloc_peak_mib"] = tracemalloc.get_traced_memory()[1] / 2 ** 20
        tracemalloc.stop()
    return out


def growth_exponent(points: list[dict], key: str = "solve", per_iteration: bool = False,
                    n_min: int = 100) -> float | None:
    """Least-squares slope of log(time) against log(N) over successful points, N >= n_min."""
    use = [p for p in points if p["success"] and p["N"] >= n_min and p.get(key)]
    if per_iteration:
        use = [p for p in use if p.get("iterations")]
    if len(use) < 2:
        return None
    return T.loglog_slope([p["N"] for p in use],
                          [p[key] / (p["iterations"] if per_iteration else 1.0) for p in use])


def _plot(results: dict[str, list[dict]], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_b, ax_m) = plt.subplots(1, 3, figsize=(15, 4.4))
    measured = sorted({p["N"] for points in results.values() for p in points})
    for series, points in results.items():
        pts = [p for p in points if p["success"]]
        if not pts:
            continue
        n = [p["N"] for p in pts]
        slope = growth_exponent(points)
        label = series + (f" (slope {slope:.2f})" if slope is not None else "")
        line, = ax_t.loglog(n, [p["solve"] for p in pts], "o-", label=label)
        ax_b.loglog(n, [p["build"] for p in pts], "o-", color=line.get_color(), label=series)
        ax_m.loglog(n, [max(p["peak_rss_mib"], 1e-2) for p in pts], "o-",
                    color=line.get_color(), label=series)
    if len(measured) > 1:
        ns = np.array(measured, dtype=float)
        for ax in (ax_t, ax_b):
            low = min(v for v in (line.get_ydata()[0] for line in ax.get_lines()))
            ax.loglog(ns, low * ns / ns[0], ":", color="gray", label="slope 1")
    ax_t.set(xlabel="N (intervals)", ylabel="median re-solve [s]", title="P1: solve time")
    ax_b.set(xlabel="N (intervals)", ylabel="build [s]", title="P1: build time")
    ax_m.set(xlabel="N (intervals)", ylabel="peak RSS above imports [MiB]",
             title="P1: memory (build + solves)")
    for ax in (ax_t, ax_b, ax_m):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "scaling.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _run_case(series: str, N: int, args: argparse.Namespace) -> dict | str:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", series, str(N),
           "--repeats", str(args.repeats)] + (["--tracemalloc"] if args.tracemalloc else [])
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.case_timeout,
                              env=dict(os.environ))
    except subprocess.TimeoutExpired:
        return f"timed out after {args.case_timeout:g} s"
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = " | ".join((proc.stderr or proc.stdout).strip().splitlines()[-3:])
        return f"exit {proc.returncode}: {tail[:300]}"
    return json.loads(lines[-1])


def _print_point(name: str, n: int, point: dict, round_: int, args: argparse.Namespace) -> None:
    if args.json:
        return
    tag = f"  (round {round_ + 1})" if args.rounds > 1 else ""
    print(f"{name:20s} N = {n:5d}  solve {T.fmt_time(point['solve']):>9s}  "
          f"build {T.fmt_time(point['build']):>9s}  it {point['iterations']}  "
          f"tf {point['tf']:.4f}  peak RSS +{point['peak_rss_mib']:.1f} MiB"
          + (f"  tracemalloc {point['tracemalloc_peak_mib']:.1f} MiB"
             if point["tracemalloc_peak_mib"] is not None else "")
          + ("" if point["success"] else "  FAILED") + tag, flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-N", type=int, default=3200, help="largest N (default 3200)")
    parser.add_argument("--repeats", type=int, default=None,
                        help="re-solves per point (default 3; --quick: 1)")
    parser.add_argument("--quick", action="store_true", help="N = 100 ... 800, one re-solve")
    parser.add_argument("--auto", action="store_true",
                        help="add fatrop with CasADi's structure detection")
    parser.add_argument("--rounds", type=int, default=1,
                        help="run every point this many times, rounds one after the other, "
                             "and keep each point's fastest round (default 1)")
    parser.add_argument("--series", nargs="+", default=None,
                        help=f"subset of {OCPKIT_SERIES + BASELINE_SERIES + EXTRA_SERIES}")
    parser.add_argument("--baselines", action="store_true", help="add the plain Opti series")
    parser.add_argument("--tracemalloc", action="store_true", help="add Python-heap peaks")
    parser.add_argument("--case-timeout", type=float, default=300.0, help="seconds per point")
    parser.add_argument("--out", type=Path, default=None, help="folder for figure and JSON")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--child", nargs=2, metavar=("SERIES", "N"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.repeats is None:
        args.repeats = 1 if args.quick else 3
    if args.repeats < 1:
        parser.error("`--repeats` must be >= 1")
    if args.rounds < 1:
        parser.error("`--rounds` must be >= 1")
    if args.child:
        print(json.dumps(child(args.child[0], int(args.child[1]), args.repeats,
                               args.tracemalloc)))
        return 0
    import _runners as R

    known = OCPKIT_SERIES + AUTO_SERIES + BASELINE_SERIES + EXTRA_SERIES
    series = list(args.series or OCPKIT_SERIES + (AUTO_SERIES if args.auto else ())
                  + (BASELINE_SERIES if args.baselines else ()))
    unknown = [s for s in series if s not in known]
    if unknown:
        parser.error(f"unknown `--series` {unknown}; valid: {list(known)}")
    notes: dict[str, str] = {}
    if R.ocpkit_available() is not None:
        for name in [s for s in series if _SERIES[s][0] == "ocpkit"]:
            notes[name] = f"skipped: {R.ocpkit_available()}"
    else:
        import ocpkit.ocp

        if not hasattr(ocpkit.ocp, "DirectCollocation"):
            for name in [s for s in series if _SERIES[s][1] == "dc"]:
                notes[name] = "skipped: ocpkit.ocp has no DirectCollocation yet"
    series = [s for s in series if s not in notes]
    ns = [n for n in (QUICK_N if args.quick else N_VALUES) if n <= args.max_N]
    out = args.out or Path(os.environ.get("OCPKIT_OUT", "out")) / "scaling"
    out.mkdir(parents=True, exist_ok=True)
    best: dict[str, dict[int, dict]] = {name: {} for name in series}
    stop: dict[str, int] = {}  # series -> first N that failed to run
    for round_ in range(args.rounds):
        for name in series:
            for n in ns:
                if n >= stop.get(name, n + 1):
                    break
                point = _run_case(name, n, args)
                if isinstance(point, str):
                    notes[name] = f"N = {n}: {point}; larger N not run"
                    stop[name] = n
                    break
                prev = best[name].get(n)
                point["solve_rounds"] = (prev["solve_rounds"] if prev else []) + [point["solve"]]
                if prev is None or point["solve"] < prev["solve"]:
                    best[name][n] = point
                else:
                    prev["solve_rounds"] = point["solve_rounds"]
                _print_point(name, n, point, round_, args)
    results = {name: [best[name][n] for n in ns if n in best[name]] for name in series}
    summary = {name: {"exponent": growth_exponent(pts),
                      "exponent_per_iteration": growth_exponent(pts, per_iteration=True),
                      "build_exponent": growth_exponent(pts, key="build")}
               for name, pts in results.items()}
    figure = _plot(results, out)
    report = {"problem": "P1 alpha=1 euler", "blas": T.blas_report(), "N": ns,
              "repeats": args.repeats, "rounds": args.rounds, "results": results,
              "summary": summary,
              "notes": notes, "figure": str(figure)}
    (out / "scaling.json").write_text(json.dumps(report, indent=2))
    if args.json:
        print(json.dumps(report, indent=2))
        return 0

    def fmt(v: float | None) -> str:
        return "—" if v is None else f"{v:.2f}"

    print(T.format_table(
        ["series", "solve exponent (N>=100)", "per iteration", "build exponent"],
        [[k, fmt(v["exponent"]), fmt(v["exponent_per_iteration"]), fmt(v["build_exponent"])]
         for k, v in summary.items()]))
    for name, note in notes.items():
        print(f"  {name}: {note}")
    print(T.blas_report())
    print(f"figure: {figure}\nnumbers: {out / 'scaling.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
