"""sqp_hpipm (CasADi's SQP with HPIPM on the stage structure) against IPOPT and fatrop, one run.

Cases: every single-phase problem of the bench library (`ocpkit.bench.problems`, its own
default guess) with RK4 multiple shooting ("ms-rk4") and Radau collocation of degree 3
("dc-radau3"), both at N = `--N` (50), and P1 (alpha = 1, N = 50 Euler, the spec's
transcription) and the P3 plan (N = 50 Euler, the bump guess of
`ocpkit.bench.reference.p3_guess`). For each case and solver: success, iterations, the
median time of `--repeats` solves from the same guess (the build excluded), the cost and
its distance to IPOPT's (relative), and the time as a ratio to IPOPT's and fatrop's of the
same run. A case a solver cannot take (a layout HPIPM refuses) is shown as "refused".

The last lines count, per transcription class, where each solver wins: the fastest among
those that succeed with IPOPT's optimum to 1e-6 (relative) or a better one.

``--exact`` adds sqp_hpipm with the exact Hessian (``convexify_strategy="none"``, no
convexification) as a fourth solver.

Run: ``python benchmarks/hpipm.py [--repeats 5] [--N 50] [--exact] [--only NAME ...] [--json]``
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402

from ocpkit.bench import make_transcription, normalize_spec, problems  # noqa: E402
from ocpkit.bench.reference import p1_ocp, p3_guess, p3_ocp  # noqa: E402
from ocpkit.errors import OCPDefinitionError, OptionError  # noqa: E402
from ocpkit.ocp import MultipleShooting  # noqa: E402

SOLVERS = ("ipopt", "fatrop", "sqp_hpipm")
#: ``--exact``: sqp_hpipm with the exact Hessian (no convexification) as a fourth column
EXACT = ("sqp_hpipm exact", "sqp_hpipm", {"convexify_strategy": "none"})
SAME = 1e-6  # relative distance to IPOPT's cost that counts as the same optimum


METHODS = (("ms-rk4", {"method": "ms", "integrator": "rk4"}),
           ("dc-radau3", {"method": "dc", "scheme": "radau", "degree": 3}))


def cases(only: list[str], N: int = 50) -> list[tuple[str, str, object, object, object]]:
    """``(name, class, make_ocp, make_transcription, guess)`` of every case."""
    out: list = [
        ("P1 alpha=1", "ms-euler", lambda: p1_ocp(1.0),
         lambda: MultipleShooting(N=50, integrator="euler"), None),
        ("P3 plan", "ms-euler", lambda: p3_ocp(weight=1.0),
         lambda: MultipleShooting(N=50, integrator="euler"), p3_guess()),
    ]
    for name, prob in problems().items():
        if "phases" in prob.features:  # a Trajectory: no stage structure for HPIPM
            continue
        for label, method in METHODS:
            spec = normalize_spec({**method, "N": N})
            out.append((f"{name} {label}", label, prob.build,
                        lambda spec=spec: make_transcription(spec), prob.initial_guess(spec)))
    return [c for c in out if not only or any(o in c[0] for o in only)]


def measure(make, transcription, guess, solver: str, repeats: int,
            options: dict | None = None, label: str | None = None) -> dict:
    """One solver on one case: the first solve, then `repeats` timed ones."""
    ocp, tr = make(), transcription()
    label = label or solver

    def solve():
        return ocp.solve(tr, solver=solver, solver_options=options, guess=guess, jit=False)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            first = solve()
            times, sol = T.repeat(solve, repeats)
    except (OCPDefinitionError, OptionError) as exc:
        return {"solver": label, "refused": str(exc).splitlines()[0][:120]}
    return {"solver": label, "success": bool(sol.success), "status": sol.status,
            "iterations": sol.stats.iterations, "solve": T.median(times),
            "build": first.stats.build_time, "cost": float(sol.cost)}


def _distance(cost: float, ref: float | None) -> float | None:
    if ref is None or not math.isfinite(cost):
        return None
    return (cost - ref) / max(1.0, abs(ref))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--N", type=int, default=50, help="intervals of the library's cases")
    p.add_argument("--only", nargs="*", default=[])
    p.add_argument("--exact", action="store_true",
                   help="also sqp_hpipm with the exact Hessian (convexify_strategy='none')")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    rows, out = [], []
    wins: dict[str, dict[str, int]] = {}
    for name, cls, make, tr, guess in cases(args.only, args.N):
        got = {s: measure(make, tr, guess, s, args.repeats) for s in SOLVERS}
        if args.exact:
            got[EXACT[0]] = measure(make, tr, guess, EXACT[1], args.repeats, EXACT[2], EXACT[0])
        ref = got["ipopt"]
        ref_cost = ref.get("cost") if ref.get("success") else None
        good = {}
        for s, m in got.items():
            m["problem"], m["class"] = name, cls
            out.append(m)
            if "refused" in m:
                rows.append([name, s, "refused", "", "", "", "", "", m["refused"]])
                continue
            d = _distance(m["cost"], ref_cost)
            if m["success"] and d is not None and d <= SAME:
                good[s] = m["solve"]
            rows.append([name, s, "yes" if m["success"] else m["status"][:24],
                         m["iterations"], T.fmt_time(m["solve"]),
                         T.ratio(m["solve"], ref.get("solve")),
                         T.ratio(m["solve"], got["fatrop"].get("solve")),
                         f"{m['cost']:.8g}", "" if d is None else f"{d:+.1e}"])
        if good:
            best = min(good, key=lambda s: good[s])
            wins.setdefault(cls, {s: 0 for s in got})[best] += 1
    if args.json:
        print(json.dumps({"blas": T.blas_report(), "repeats": args.repeats, "rows": out,
                          "wins": wins}))
        return 0
    print(f"sqp_hpipm against IPOPT and fatrop; medians of {args.repeats} solves (build "
          "excluded)")
    print(T.blas_report())
    print(T.format_table(["case", "solver", "ok", "iter", "solve", "/ ipopt", "/ fatrop",
                          "cost", "vs ipopt"], rows))
    for cls, count in wins.items():
        print(f"fastest with IPOPT's optimum (to {SAME:g}) or better, {cls}: "
              + ", ".join(f"{s} {n}" for s, n in count.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
