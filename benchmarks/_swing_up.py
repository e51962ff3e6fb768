"""The swing-up section of ``benchmarks/refinement.py``: shooting against collocation.

A cart-pole swing-up (the tests' model, `tests/_cartpole.py`) refined to ``tol`` from
N = ``n0`` with `MultipleShooting` (RK4; ``Refinement(shooting="order")``, the default:
substeps before splits, splits where the controls need them), the same with
``shooting="split"`` (every interval over the tolerance split; with a time budget), and
`DirectCollocation` (Radau 3). Each run builds a fresh OCP, so every round's build is in
its wall time; medians of ``repeats``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ocpkit.ocp import DirectCollocation, MultipleShooting, Refinement  # noqa: E402
from tests._cartpole import swing_up  # noqa: E402

QUIET = {"print_time": False}


def run(make_transcription, refinement: Refinement, repeats: int) -> dict:
    """Median wall time and the last run's numbers of one refined solve."""
    times, sol = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = swing_up().solve(make_transcription(), solver_options=QUIET, refine=refinement)
        times.append(time.perf_counter() - t0)
    last = sol.stats.mesh_history[-1]
    return {"N": sol.N, "wall_time": statistics.median(times),
            "rounds": len(sol.stats.mesh_history),
            "success": bool(sol.success), "status": sol.status, "cost": sol.cost,
            "max_error": last["max_error"], "control_error": last.get("control_error"),
            "substeps": last.get("substeps"), "final_miss": sol.verdict.final_error}


def swing_up_section(tol: float, n0: int, repeats: int, with_split: bool,
                     split_budget: float) -> dict:
    """The numbers of the three refinements (``"split"`` only if `with_split`)."""
    out = {
        "shooting": run(lambda: MultipleShooting(N=n0), Refinement(tol), repeats),
        "collocation": run(lambda: DirectCollocation(N=n0), Refinement(tol), repeats),
    }
    if with_split:
        out["shooting_split"] = run(
            lambda: MultipleShooting(N=n0),
            Refinement(tol, shooting="split", max_time=split_budget, max_rounds=30), 1)
    return out


def print_section(res: dict, tol: float, n0: int, repeats: int, fmt) -> None:
    """The table of `swing_up_section`'s numbers; `fmt` formats a time."""
    dc = res["collocation"]
    print(f"\ncart-pole swing-up, refine={tol:g} from N = {n0}, IPOPT; fresh OCP each run "
          f"(builds included), medians of {repeats}")
    rows = [("MultipleShooting RK4, shooting='order' (default)", res["shooting"]),
            ("DirectCollocation Radau 3", dc)]
    if "shooting_split" in res:
        rows.append(("MultipleShooting RK4, shooting='split' (1 run)", res["shooting_split"]))
    for name, r in rows:
        extra = "" if r["substeps"] is None else f", {r['substeps']} substep(s)"
        print(f"  {name:50s} N = {r['N']:5d} ({r['N'] / dc['N']:.2f}x){extra}, "
              f"{fmt(r['wall_time'])} ({r['wall_time'] / dc['wall_time']:.2f}x), "
              f"{r['rounds']} rounds, {r['status']}, cost {r['cost']:.6f}, "
              f"re-simulated final miss {r['final_miss']:.1e}")
