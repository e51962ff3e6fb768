"""P3: plan a planar quadrotor around an obstacle, blow it off course, bring it back with LQR.

1. Nominal plan: hover at (0, 0, 5, 0, 0, 0) to hover at (10, 0, 7, 0, 0, 0), free final
   time, N = 50 forward-Euler intervals, cost ``tf + h sum_k ||u_k - u_hover||^2``, thrusts
   in ``[0, 0.75 m g]``, clearance 3 from (5, 5) at every node (drawn as a disk of radius
   1.5 = 3 - 1.5 l). Reference: tf = 8.534734, cost 11.172333.
2. Open loop in the homework's wind field: the nominal thrusts, ``v += dt * wind(x, y)``
   after each Euler step of ``dt = h``. Reference: ends 8.58 from the goal, closest
   approach to (5, 5) 1.84.
3. Closed loop: gain-scheduled LQR (one continuous-time LQR gain per plan node, the node
   nearest to the current state, thrusts clipped). Reference: final error 0.875, closest
   approach 2.671, and the spec's gain ``K_0``.

How the homework simulated (found by reproducing its numbers): ``dt = tf / N`` and N steps;
the wind is added after each Euler step and evaluated at the *new* position (evaluated at
the old one, i.e. inside the Euler step, gives 8.12 / 2.27 / 0.821 / 2.604 instead); the
wind grid is sampled x-major (``meshgrid(..., indexing="ij")``); the nearest node is sought
among all N + 1 nodes in the full-state 2-norm, and the final node uses the last nominal
control for its linearization and its feedforward (its gain is never picked in this run).
The nearest-node rule relies on that lockstep: with ``dt = h / 10`` or RK4 it locks onto
the start hover's node and never leaves; ``--schedule time`` tracks in every setting.

The homework's plan is inaccurate: forward Euler with N = 50 and the clearance imposed at
the nodes only. Its controls, integrated accurately (CVODES), cut 0.81 (in the constraint's
units, squared distance) into the obstacle between nodes and miss the goal by 0.09. The
example prints that verdict (`ocpkit.ocp.solution.verdict`) and, beside it, an accurate plan:
Radau collocation, N = 100, degree 3, clearance at every collocation point, whose
re-simulation keeps the clearance to 1e-3 of (1 + 9) and ends within 1e-5 of its final
state. Tracking in the wind below uses the homework's plan, as the homework does.

The plan has many local optima: the obstacle is enforced at the nodes only, and which pair
of consecutive nodes straddles the circle picks one of them (costs 11.169 to 11.57 within a
few tenths of a second of tf). The reference is the one the homework's SLSQP reaches from
the straight line; IPOPT from that straight line reaches another (11.572). The default
guess here (`ocpkit.bench.reference.p3_guess`) is the straight line lifted over the
obstacle by a skewed bump, hover thrust, tf = 10; IPOPT converges from it to the reference.

Run: ``python examples/04_quadrotor_gain_scheduling.py [--out DIR] [--schedule nearest|time]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from _common import output_dir, parse, parser, save_figure

from ocpkit.bench.reference import (
    P3_GOAL,
    P3_OBSTACLE,
    P3_START,
    p3_guess,
    p3_line_guess,
    p3_ocp,
)
from ocpkit.controllers import GainScheduledLQR, Simulation, simulate
from ocpkit.dynamics import WindField
from ocpkit.ocp import DirectCollocation, MultipleShooting, Solution
from ocpkit.ocp.solution.verdict import verdict
from ocpkit.plotting import plot_controls, plot_quadrotor_paths

NAME = "04_quadrotor_gain_scheduling"
START = np.array(P3_START)
GOAL = np.array(P3_GOAL)
CENTRE = P3_OBSTACLE[:2]
CLEARANCE = P3_OBSTACLE[2]  # planning constraint at every node
DRAWN_RADIUS = 1.5       # 3 - 1.5 l: the obstacle without the vehicle's bubble
N = 50
Q = 100.0 * np.diag([1.0, 0.1, 1.0, 0.1, 0.1, 0.1])
R = np.eye(2)

def solve_quadrotor_plan(
    n: int = N,
    *,
    solver: str = "ipopt",
    solver_options: Mapping[str, Any] | None = None,
    guess: str = "bump",
) -> Solution:
    """Solve the P3 plan (N = 50, Euler) and return the `Solution`.

    Parameters
    ----------
    n : int, optional
        Number of intervals.
    solver : str, optional
        The NLP solver, as for `OCP.solve`.
    solver_options : mapping, optional
        Its options, as for `OCP.solve`.
    guess : {"bump", "straight_line"}
        ``"bump"``: `ocpkit.bench.reference.p3_guess`, which reaches the reference optimum;
        ``"straight_line"``: the homework's guess (the line, hover thrust, tf = 10).
    """
    if guess == "bump":
        start = p3_guess()
    elif guess == "straight_line":
        start = p3_line_guess()
    else:
        raise ValueError(f"`guess` must be 'bump' or 'straight_line', got {guess!r}")
    return p3_ocp().solve(MultipleShooting(N=n, integrator="euler"), solver=solver,
                          solver_options=solver_options, guess=start)


#: The accurate plan printed beside the homework's (see the module docstring).
ACCURATE = DirectCollocation(N=100, degree=3, path_at_collocation=True)


def solve_accurate_plan() -> Solution:
    """The P3 plan on `ACCURATE` (Radau collocation, N = 100), from the bump guess."""
    return p3_ocp().solve(ACCURATE, guess=p3_guess())


def track_in_wind(
    plan: Solution, schedule: str = "nearest", wind: WindField | None = None,
    disturbance_mode: str = "after_step",
) -> tuple[Simulation, Simulation, GainScheduledLQR]:
    """Open-loop and gain-scheduled closed-loop runs of `plan` in the wind.

    Both take N steps of ``dt = tf / N`` from the start hover, with the wind applied as the
    homework does (`disturbance_mode="after_step"`).

    Returns
    -------
    open_loop, closed_loop : Simulation
    controller : GainScheduledLQR
    """
    quad = plan.model
    wind = WindField.homework() if wind is None else wind
    dt, steps = plan.tf / plan.N, plan.N
    open_loop = simulate(quad, plan.u, START, dt, steps, disturbance=wind,
                         disturbance_mode=disturbance_mode)
    controller = GainScheduledLQR(quad, plan, Q, R, schedule=schedule)
    closed_loop = simulate(quad, controller, START, dt, steps, disturbance=wind,
                           disturbance_mode=disturbance_mode)
    return open_loop, closed_loop, controller


def _run_numbers(sim: Simulation) -> dict[str, float]:
    return {"final_error": float(np.linalg.norm(sim.final - GOAL)),
            "closest_approach": float(sim.distance_to(CENTRE).min())}


def main(argv: Sequence[str] | None = None) -> dict:
    """Run the example; return its key numbers (plan, open and closed loop, K_0, figures)."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--schedule", choices=["nearest", "time"], default="nearest",
                   help="gain-scheduling rule (default: nearest node, as in the homework)")
    args = parse(p, argv)
    folder = output_dir(NAME, args.out)

    plan = solve_quadrotor_plan()
    plan.raise_for_status()
    wind = WindField.homework()
    open_loop, closed_loop, gs = track_in_wind(plan, args.schedule, wind)
    quad = plan.model
    clearance = np.hypot(plan.state("x") - CENTRE[0], plan.state("y") - CENTRE[1])
    accurate = solve_accurate_plan()
    verdicts = {"homework": verdict(plan), "accurate": verdict(accurate)}
    result = {
        "verdicts": {k: v.as_dict() for k, v in verdicts.items()},
        "accurate_plan": {"transcription": repr(ACCURATE), "tf": float(accurate.tf),
                          "cost": float(accurate.cost), "success": bool(accurate.success)},
        "plan": {"tf": float(plan.tf), "cost": float(plan.cost), "success": bool(plan.success),
                 "iterations": int(plan.stats.iterations),
                 "solve_time": float(plan.stats.solve_time),
                 "min_clearance": float(clearance.min()),
                 "thrust_range": [float(plan.u.min()), float(plan.u.max())]},
        "open_loop": _run_numbers(open_loop),
        "closed_loop": _run_numbers(closed_loop),
        "schedule": args.schedule,
        "K0": gs.gains[0].tolist(),
        "riccati_failed_nodes": np.flatnonzero(~gs.riccati_ok).tolist(),
        "figures": [],
    }

    paths = plot_quadrotor_paths(
        {"nominal plan": plan, "accurate plan (collocation, N = 100)": accurate,
         "open loop in wind": open_loop,
         f"GS-LQR ({args.schedule}) in wind": closed_loop},
        obstacle=(*CENTRE, DRAWN_RADIUS), margin=CLEARANCE, wind=wind,
        half_length=quad.params["l"], every=10, goal=GOAL[[0, 2]],
        dashed=["nominal plan", "accurate plan (collocation, N = 100)"],
        title="P3: planar quadrotor, nominal plan and tracking in the wind")
    thrusts = plot_controls(closed_loop.t, closed_loop.u, quad.control_names,
                            bounds=quad.control_bounds, label=f"GS-LQR ({args.schedule})",
                            bound_label="thrust bound",
                            title="Thrusts: GS-LQR in the wind against the plan")
    for ax, c in zip(thrusts.axes, range(quad.nu)):
        ax.stairs(plan.u[:, c], plan.t, color="black", ls="--", lw=1.2, baseline=None,
                  label="nominal plan")
        ax.axhline(quad.hover_thrust, color="tab:green", lw=0.8, ls=":", label="hover m g / 2")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8)
    for fig, filename in ((paths, "paths.png"), (thrusts, "thrusts.png")):
        result["figures"].append(str(save_figure(fig, folder, filename)))

    ol, cl = result["open_loop"], result["closed_loop"]
    print(f"plan: tf = {plan.tf:.6f} s, cost = {plan.cost:.6f} (reference 8.534734, 11.172333), "
          f"{plan.stats.iterations} iterations, {1e3 * plan.stats.solve_time:.1f} ms")
    print(f"  min clearance {clearance.min():.4f} (>= {CLEARANCE}), thrusts in "
          f"[{plan.u.min():.2f}, {plan.u.max():.2f}] N")
    hw, acc = verdicts["homework"], verdicts["accurate"]
    print(
        f"  the homework's plan (Euler, N = 50) is {'accurate' if hw.accurate else 'INACCURATE'}: "
          f"re-simulated with CVODES it cuts {hw.path_violation:.2f} into the obstacle between "
          f"nodes and misses its final state by {hw.final_error:.3f}")
    print(f"accurate plan ({ACCURATE!r}): tf = {accurate.tf:.6f} s, cost = {accurate.cost:.6f}, "
          f"{accurate.stats.iterations} iterations")
    print(f"  {acc.summary()}")
    print(f"open loop in wind:   final error {ol['final_error']:.4f} (ref 8.58), "
          f"closest approach {ol['closest_approach']:.4f} (ref 1.84)")
    print(f"GS-LQR ({args.schedule}): final error {cl['final_error']:.4f} (ref 0.875), "
          f"closest approach {cl['closest_approach']:.4f} (ref 2.671)")
    print("K_0 =\n" + np.array2string(gs.gains[0], precision=4, suppress_small=True))
    print("figures: " + ", ".join(result["figures"]))
    return result


if __name__ == "__main__":
    main(__import__("sys").argv[1:])
