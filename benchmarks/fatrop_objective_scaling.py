"""fatrop and the objective scale: iterations with ocpkit's rule against forced scales.

ocpkit scales fatrop's objective by IPOPT's gradient-based rule, ``s = min(1, 100 /
||grad f(x0)||_inf)`` (`ocpkit.ocp.solvers.scaling`). This script measures what that buys,
and what a "well-scaled" cost (the same problem with a smaller forced ``s``) would give, in
iterations:

1. the P3 MPC problem solved cold from P3's start (`ocpkit.bench.mpc_reference`, N = 20
   RK4 steps, the homework's weights: start gradient 200), fatrop with the rule and with
   forced scales, against IPOPT (which scales itself);
2. fatrop started at IPOPT's optimum of that problem, at each scale;
3. every problem of the bench library at N = 50 (multiple shooting, RK4, and collocation):
   the rule's scale and fatrop's iterations with the rule and unscaled.

Forcing a scale replaces `ObjectiveScaling.scale` inside this process only (the scale
enters the NLP as a parameter, so nothing is rebuilt differently). Iterations are
deterministic: no repeats are needed.

Run: ``python benchmarks/fatrop_objective_scaling.py [--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)  # before numpy loads OpenBLAS (kept if the user set the variables)

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402

import ocpkit.ocp.solvers.scaling as scaling  # noqa: E402
from ocpkit.bench.mpc_reference import P3_START, p3_mpc_ocp  # noqa: E402
from ocpkit.bench.problems import problems  # noqa: E402
from ocpkit.ocp import DirectCollocation, MultipleShooting  # noqa: E402

SCALES = (1.0, 0.5, 0.2, 0.15, 0.05, 0.015, 0.01, 0.005, 1e-3)
MAX_ITER = 1000


@contextlib.contextmanager
def forced_scale(s: float | None):
    """fatrop's objective scale forced to `s` (None: ocpkit's rule)."""
    original = scaling.ObjectiveScaling.scale
    if s is not None:
        scaling.ObjectiveScaling.scale = lambda self, w0, p: s
    try:
        yield
    finally:
        scaling.ObjectiveScaling.scale = original


def _p3() -> object:
    ocp = p3_mpc_ocp()
    ocp.initial_state(P3_START)
    return ocp


def _row(sol) -> dict:
    return {"iterations": int(sol.stats.iterations), "success": bool(sol.success),
            "cost": float(sol.cost), "status": sol.status,
            "scale": float(sol.stats.objective_scale)}


def p3_rows() -> dict:
    tr = MultipleShooting(N=20, integrator="rk4")
    opts = {"fatrop.max_iter": MAX_ITER}
    ipopt = _p3().solve(tr, "ipopt")
    out = {"ipopt": _row(ipopt), "cold": {}, "from_ipopt": {}}
    for s in (None, *SCALES):
        key = "rule" if s is None else f"{s:g}"
        with forced_scale(s):
            out["cold"][key] = _row(_p3().solve(tr, "fatrop", opts))
            out["from_ipopt"][key] = _row(_p3().solve(tr, "fatrop", opts, guess=ipopt))
    return out


def bench_rows() -> list[dict]:
    rows = []
    for name, prob in problems().items():
        for tr in (MultipleShooting(N=50, integrator="rk4"), DirectCollocation(N=50)):
            row = {"problem": name, "method": tr.name}
            for key, s in (("rule", None), ("unscaled", 1.0)):
                try:
                    ocp = prob.build()
                    guess = prob.initial_guess({"method": tr.name, "N": 50})
                    with forced_scale(s):
                        sol = ocp.solve(tr, "fatrop", {"fatrop.max_iter": MAX_ITER}, guess=guess)
                    row[key] = {"iterations": int(sol.stats.iterations),
                                "success": bool(sol.success),
                                "scale": float(getattr(sol.stats, "objective_scale", 1.0))}
                except Exception as exc:  # a problem fatrop cannot take: reported, not fatal
                    row[key] = {"error": f"{type(exc).__name__}: {str(exc).splitlines()[0][:80]}"}
            rows.append(row)
    return rows


def _cell(r: dict) -> str:
    if "error" in r:
        return r["error"][:40]
    return f"{r['iterations']}{'' if r['success'] else ' (failed)'}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p3, bench = p3_rows(), bench_rows()
    if args.json:
        print(json.dumps({"p3": p3, "bench": bench}))
        return 0
    ip = p3["ipopt"]
    print(f"P3 MPC problem, cold from P3's start (N = 20, RK4); IPOPT: {ip['iterations']} "
          f"iterations, J = {ip['cost']:.4f}")
    table = [[k, f"{c['scale']:.3g}", _cell(c), f"{c['cost']:.4f}", _cell(w), f"{w['cost']:.4f}"]
             for (k, c), w in zip(p3["cold"].items(), p3["from_ipopt"].values())]
    print(T.format_table(["fatrop scale", "s used", "cold: iterations", "cold: J",
                          "from IPOPT: iterations", "from IPOPT: J"], table))
    print()
    table = [[r["problem"], r["method"], f"{r['rule'].get('scale', float('nan')):.3g}",
              _cell(r["rule"]), _cell(r["unscaled"])] for r in bench]
    print(T.format_table(["bench problem", "method", "rule's s", "rule: iterations",
                          "unscaled: iterations"], table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
