"""``jit="auto"`` against interpreted functions (``jit=False``) on P1 and P3 (issue 21 part 3).

For each problem (multiple shooting, N = 50, IPOPT), in one run:

- **first solve, empty cache**: a new OCP's build + solve, with ``jit=False`` and with
  ``jit="auto"`` (a fresh empty cache each round, the two alternating; after an ``"auto"``
  round its compiling child, if any, is killed, so that it does not slow the next row).
  ``"auto"`` must be no slower: the ratio is auto / interpreted. **auto's part**: the time
  the first solve spent on ``jit="auto"`` (the index key and the cache look-up; the
  compile starts at the second solve), measured inside;
- **compile**: how long after the first solve the compiled library was ready, the compile
  started right after it (wall time; the child is niced);
- **first solve, cached**: a new OCP's build + solve with ``jit="auto"`` when the library is
  in the cache (it is used by that first solve);
- **re-solve**: medians of re-solves after the switch against interpreted re-solves of the
  same problem (interleaved), and whether iterations and cost are the same.

Run: ``python benchmarks/jit_auto.py [--repeats R] [--json]`` (~3 min on 2 busy cores,
most of it waiting for the two compiles).
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import signal  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import ocpkit.ocp.nlp.built as built  # noqa: E402
from ocpkit.bench.reference import p1_ocp, p3_ocp  # noqa: E402
from ocpkit.ocp import MultipleShooting  # noqa: E402

PROBLEMS = {"P1": p1_ocp, "P3": p3_ocp}
WAIT_S = 600.0


def _tr() -> MultipleShooting:
    return MultipleShooting(N=50)


def _first(problem, jit):
    """A new OCP's build + solve [s], the OCP and its solution."""
    ocp = problem()
    t0 = time.perf_counter()
    sol = ocp.solve(_tr(), jit=jit)
    return time.perf_counter() - t0, ocp, sol


class _Timed:
    """A function of `built` (``switch_when_ready``) wrapped: the seconds each call took,
    appended to `times`.
    """

    def __init__(self, name: str, times: list) -> None:
        self.name, self.inner, self.times = name, getattr(built, name), times

    def __call__(self, nlp):
        t0 = time.perf_counter()
        try:
            return self.inner(nlp)
        finally:
            self.times.append(time.perf_counter() - t0)


def _kill(ocp) -> None:
    """Stop the background compile of `ocp`'s NLP (a benchmark round's, not to be used):
    the compiler's process group (its pid is in the lock file once it runs).
    """
    job = ocp.build(_tr(), jit="auto").compiling.job
    if job is None or not job.forked:
        return
    end = time.monotonic() + 5.0
    text = ""
    while time.monotonic() < end and not text.isdigit():
        with contextlib.suppress(OSError):
            text = job.lock.read_text().strip()
        time.sleep(0.005)
    if not text.isdigit():
        return
    with contextlib.suppress(ProcessLookupError):
        os.killpg(int(text), signal.SIGKILL)
    while time.monotonic() < end and os.path.exists(f"/proc/{text}"):
        time.sleep(0.005)  # adopted by the system, which reaps it


def _ready(ocp) -> float:
    """Wait for the background compile of `ocp`'s NLP; seconds waited (0: none pending)."""
    nlp = ocp.build(_tr(), jit="auto")
    if nlp.compiling is None or nlp.compiling.job is None:
        return 0.0
    t0 = time.perf_counter()
    nlp.compiling.job.wait(WAIT_S)
    return time.perf_counter() - t0


def measure(name: str, repeats: int) -> dict:
    problem = PROBLEMS[name]
    interp, auto, part = [], [], []
    times: list[float] = []
    wrapped = [_Timed(name, times) for name in ("switch_when_ready",)]
    for w in wrapped:
        setattr(built, w.name, w)
    try:
        for k in range(repeats):
            with tempfile.TemporaryDirectory() as cache:
                os.environ["OCPKIT_JIT_CACHE"] = cache
                order = (False, "auto") if k % 2 == 0 else ("auto", False)
                for jit in order:
                    times.clear()
                    t, ocp, _ = _first(problem, jit)
                    if jit == "auto":
                        auto.append(t)
                        part.append(sum(times))
                        _kill(ocp)
                    else:
                        interp.append(t)
    finally:
        for w in wrapped:
            setattr(built, w.name, w.inner)
    with tempfile.TemporaryDirectory() as cache:
        os.environ["OCPKIT_JIT_CACHE"] = cache
        t, ocp_auto, _ = _first(problem, "auto")
        compile_s = t + _ready(ocp_auto)
        cached = [_first(problem, "auto")[0] for _ in range(repeats)]
        ocp_plain = problem()
        ref = ocp_plain.solve(_tr(), jit=False)
        sol = ocp_auto.solve(_tr(), jit="auto")  # the switch
        switched = isinstance(ocp_auto.build(_tr(), jit="auto").source, str)
        t_plain, t_comp = [], []
        for _ in range(repeats):
            for ocp, times in ((ocp_plain, t_plain), (ocp_auto, t_comp)):
                t0 = time.perf_counter()
                ocp.solve(_tr(), jit="auto" if ocp is ocp_auto else False)
                times.append(time.perf_counter() - t0)
    return {
        "first_interpreted_s": T.median(interp), "first_auto_s": T.median(auto),
        "first_ratio": T.median(auto) / T.median(interp), "auto_part_s": T.median(part),
        "compile_ready_s": compile_s, "first_cached_s": T.median(cached),
        "resolve_interpreted_s": T.median(t_plain), "resolve_compiled_s": T.median(t_comp),
        "resolve_speedup": T.median(t_plain) / T.median(t_comp), "switched": switched,
        "same_iterations": sol.stats.iterations == ref.stats.iterations,
        "cost_rel_diff": abs(sol.cost - ref.cost) / abs(ref.cost),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--problems", nargs="+", default=list(PROBLEMS), choices=list(PROBLEMS))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    os.environ.pop("OCPKIT_JIT", None)  # jit="auto" on, whatever the shell says
    p1_ocp().solve(_tr(), jit=False)  # the IPOPT plugin loaded before any row
    results = {name: measure(name, args.repeats) for name in args.problems}
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(T.blas_report())
    rows = [[name, T.fmt_time(r["first_interpreted_s"]), T.fmt_time(r["first_auto_s"]),
             f"{r['first_ratio']:.2f}", T.fmt_time(r["auto_part_s"]),
             T.fmt_time(r["compile_ready_s"]),
             T.fmt_time(r["first_cached_s"]), T.fmt_time(r["resolve_interpreted_s"]),
             T.fmt_time(r["resolve_compiled_s"]), f"{r['resolve_speedup']:.2f}x",
             "yes" if r["same_iterations"] else "NO", f"{r['cost_rel_diff']:.1e}"]
            for name, r in results.items()]
    print(T.format_table(
        ["problem", "1st jit=False", "1st auto", "auto/False", "auto's part", "compiled after",
         "1st cached", "re-solve False", "re-solve compiled", "speed-up", "same iters",
         "cost diff"], rows))
    print(f"medians of {args.repeats} repeats; first solves: build + solve of a new OCP, "
          "empty cache")


if __name__ == "__main__":
    main()
