"""The first solve of a new problem (build + solve, empty JIT cache): the default path
(``solver="auto"``) against ``solver="ipopt"`` (issue 21: "no slower than today's
interpreted first solve"), with where the default path's first solve spends its time.

Each measurement is one fresh Python process (``--repeats R`` of them per problem and
side, the two sides alternating): it imports ocpkit, loads the ``nlpsol`` plugins (a
one-off ``dlopen`` of a few ms per process, not a cost of a new problem), states the
problem, then times one ``ocp.solve(tr, guess=...)`` (build + solve). ``jit`` is left at
its default (``"auto"``: the first solve of an NLP of at least 100 variables hashes its
index key and looks the cache up) with ``$OCPKIT_JIT_CACHE`` an empty private folder per
process, unless ``--jit-off`` (``$OCPKIT_JIT=off``).

Problems: every single-phase bench-library problem at MS RK4, N = 50, with its own guess
(as ``benchmarks/default_path.py``), and the users' problems of ``benchmarks/_users.py``.

The breakdown (milliseconds, exclusive: a step's time without the steps inside it, so the
columns add up to the first solve) times ocpkit's own functions from the outside (wrapped
in the child process, a few microseconds each): ``rule`` (``solver="auto"``'s choice),
``options`` (the solver's options, checked and merged), ``spec`` (the statement's
expressions), ``transcribe`` (the transcription's
expressions), ``structure`` (the stage structure: `try_stage_structure`, `structure_of`),
``cost`` (the NaN-safe, scaled cost: `solver_problem`), ``nlpsol`` (CasADi's solver
construction, derivatives included: fatrop's ``blocksparsity`` is in it), ``warm`` (the
warm-start instance, when built), ``finish`` (the rest of `NLPBuilder.finish`: index maps,
the trajectory function), ``hazard`` (`nan_hazard`), ``worker`` (the watched child's
fork), ``jit`` (``jit="auto"``'s key and look-up), ``start`` (the start point),
``checks`` (the start-point guard, the count of free variables), ``run`` (the solver's
call itself), ``solution`` (the `Solution`), ``other`` (the rest: bounds, the fallback's
bookkeeping, lazy imports).

The table gives, per problem, the solver the default path ran, the median first solve of
each side, their ratio default / ipopt, whether both reached the same cost, and the
geometric mean of the ratios; then both sides' breakdowns (median of each column over the
repeats, default / ipopt). ``--against DIR`` measures the ocpkit of another checkout (its
root, say ``git archive <commit> | tar -x -C DIR``) in the same run, alternating with this
one's, and adds its columns: before and after from one command. The order of the sides
is reversed every other repeat.

Run: ``python benchmarks/first_solve.py [--repeats 3] [--only NAME ...] [--jit-off]
[--against DIR] [--json]`` (about 3 min at 3 repeats on 2 busy cores, twice that with
``--against``).
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

#: The breakdown's columns, in order.
PARTS = ("rule", "options", "spec", "transcribe", "structure", "cost", "nlpsol", "warm",
         "finish", "hazard", "worker", "jit", "start", "checks", "run", "solution", "other")


class Timers:
    """Exclusive wall time per label of wrapped functions (nested calls subtracted)."""

    def __init__(self) -> None:
        self.spent: dict[str, float] = defaultdict(float)
        self._stack: list[float] = []

    def wrap(self, label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            self._stack.append(0.0)
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent = time.perf_counter() - t0
                inner = self._stack.pop()
                self.spent[label] += spent - inner
                if self._stack:
                    self._stack[-1] += spent
        return timed


def instrument(timers: Timers) -> None:
    """Wrap the functions of the breakdown where the first solve looks them up."""
    from ocpkit.ocp import problem
    from ocpkit.ocp.nlp import builder, built
    from ocpkit.ocp.session import auto, core, diagnostics, guard
    from ocpkit.ocp.solvers.watched_worker import WatchedWorker
    from ocpkit.ocp.statement.view import StatementView
    from ocpkit.ocp.transcriptions.base import Transcription

    def patch(owner: Any, name: str, label: str) -> None:
        if hasattr(owner, name):  # an older checkout (``--against``) may lack one
            setattr(owner, name, timers.wrap(label, getattr(owner, name)))

    patch(auto, "resolve", "rule")
    patch(core, "resolve_options", "options")
    patch(StatementView, "spec", "spec")
    patch(Transcription, "transcribe", "transcribe")
    for name in ("try_stage_structure", "structure_of"):
        patch(builder, name, "structure")
    patch(builder, "solver_problem", "cost")
    patch(builder, "build_nlpsol", "nlpsol")
    patch(builder.NLPBuilder, "finish", "finish")
    patch(built, "build_nlpsol", "warm")  # `NLP.warm_solver`'s
    patch(built, "nan_hazard", "hazard")
    patch(built, "switch_when_ready", "jit")
    patch(WatchedWorker, "_start", "worker")
    patch(built.NLP, "_run", "run")
    patch(problem, "start_point", "start")
    patch(diagnostics, "make_solution", "solution")
    for name in ("check_start", "over_constrained"):
        patch(guard, name, "checks")


def cases() -> dict[str, tuple[Callable[[], Any], Callable[[], Any], Callable[[], Any]]]:
    """``name -> (make OCP, make transcription, make guess)`` of every problem measured."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from _users import USERS

    from ocpkit.bench import get_problem, make_transcription, parse_method, problems
    from ocpkit.ocp import OCP

    spec = {**parse_method("ms-rk4"), "N": 50}
    out: dict[str, tuple] = {}
    for name in problems():
        p = get_problem(name)
        if not isinstance(p.build(), OCP):  # phases: not a single OCP
            continue
        out[name] = (p.build, lambda: make_transcription(spec),
                     lambda p=p: p.initial_guess(spec))
    for name, (make, tr) in USERS.items():
        out[name] = (make, tr, lambda: None)
    return out


def child(name: str, solver: str) -> dict:
    """One first solve of `name` with `solver`, in this (fresh) process."""
    import casadi as ca

    make, make_tr, make_guess = cases()[name]
    for plugin in ("ipopt", "fatrop"):
        ca.has_nlpsol(plugin)  # loads the plugin: once per process, not per problem
    timers = Timers()
    instrument(timers)
    ocp, tr, guess = make(), make_tr(), make_guess()
    t0 = time.perf_counter()
    sol = ocp.solve(tr, solver=solver, guess=guess)
    total = time.perf_counter() - t0
    parts = {k: timers.spent.get(k, 0.0) for k in PARTS if k != "other"}
    parts["other"] = total - sum(parts.values())
    return {"total": total, "parts": parts, "solver": sol.stats.solver,
            "success": bool(sol.success), "cost": float(sol.cost),
            "iterations": sol.stats.iterations}


def measure(name: str, solver: str, jit_off: bool, tree: str | None = None) -> dict:
    """`child` in a fresh interpreter with an empty JIT cache, importing the ocpkit of
    `tree` (a checkout's root; None: this one's).
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = os.path.abspath(tree or os.path.join(os.path.dirname(__file__), ".."))
    with tempfile.TemporaryDirectory() as cache:
        env["OCPKIT_JIT_CACHE"] = cache
        if jit_off:
            env["OCPKIT_JIT"] = "off"
        else:
            env.pop("OCPKIT_JIT", None)
        out = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", name,
                              solver], env=env, capture_output=True, text=True, timeout=600,
                             check=False)
    if out.returncode:
        raise RuntimeError(f"{name} ({solver}): {out.stderr.strip()[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.1f}"


def _median(runs: list[dict], part: str | None = None) -> float:
    """The median first solve over `runs` [s], or of one of its parts."""
    return statistics.median(r["total"] if part is None else r["parts"][part] for r in runs)


def _geomean(values: list[float]) -> float:
    return math.exp(sum(math.log(v) for v in values) / len(values)) if values else float("nan")


def report(results: dict[str, dict], repeats: int, jit_off: bool, against: str | None) -> dict:
    """Print the tables of `results` (``name -> side -> runs``); return the geometric means."""
    rows, parts, ratios, before = [], [], [], []
    for name, runs in results.items():
        a, i = _median(runs["auto"]), _median(runs["ipopt"])
        ratios.append(a / i)
        last, ref = runs["auto"][-1], runs["ipopt"][-1]
        same = abs(last["cost"] - ref["cost"]) <= 1e-6 * max(1.0, abs(ref["cost"]))
        row = [name, last["solver"], _ms(a), _ms(i), f"{a / i:.2f}x", "yes" if same else "no"]
        if against:
            a0, i0 = _median(runs["auto@"]), _median(runs["ipopt@"])
            before.append(a0 / i0)
            row += [_ms(a0), _ms(i0), f"{a0 / i0:.2f}x"]
        rows.append(row)
        parts.append([name] + [f"{_ms(_median(runs['auto'], k))}/{_ms(_median(runs['ipopt'], k))}"
                               for k in PARTS])
    print(f"\nfirst solve (build + solve), median of {repeats} fresh processes each"
          f"{' ($OCPKIT_JIT=off)' if jit_off else ''}")
    heads = ["problem", "default ran", "default ms", "ipopt ms", "default / ipopt", "same cost"]
    if against:
        heads += ["against: default ms", "ipopt ms", "default / ipopt"]
    print(T.format_table(heads, rows))
    geo = {"geomean": _geomean(ratios)}
    print(f"geometric mean default / ipopt: {geo['geomean']:.2f}x over {len(ratios)} problems")
    if against:
        geo["geomean_against"] = _geomean(before)
        print(f"geometric mean default / ipopt of {against}: {geo['geomean_against']:.2f}x")
    print("\nthe first solve's parts, ms, default path / ipopt (exclusive; see the docstring)")
    print(T.format_table(["problem", *PARTS], parts))
    return geo


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", nargs="+", default=None, help="problem names")
    ap.add_argument("--jit-off", action="store_true", help="$OCPKIT_JIT=off")
    ap.add_argument("--against", default=None, metavar="DIR",
                    help="also measure the ocpkit of another checkout (its root), alternating")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(*args.child)))
        return
    names = [n for n in cases() if args.only is None or n in args.only]
    print(T.blas_report())
    sides = [("auto", None), ("ipopt", None)]
    if args.against:
        sides += [("auto", args.against), ("ipopt", args.against)]
    results: dict[str, dict] = {}
    for name in names:
        runs: dict[str, list] = {side + ("@" if tree else ""): [] for side, tree in sides}
        for rep in range(args.repeats):
            for side, tree in sides if rep % 2 == 0 else sides[::-1]:  # no order favoured
                runs[side + ("@" if tree else "")].append(measure(name, side, args.jit_off, tree))
        results[name] = runs
        print(f"  {name}: {runs['auto'][-1]['solver']}, {_ms(_median(runs['auto']))} "
              f"/ {_ms(_median(runs['ipopt']))} ms", flush=True)
    geo = report(results, args.repeats, args.jit_off, args.against)
    if args.json:
        print(json.dumps({"results": results, **geo}))


if __name__ == "__main__":
    main()
