"""P3 in the homework's wind: MPC against gain-scheduled LQR, TVLQR and open loop.

Every controller flies the same plant: the planar quadrotor from the start hover
(0, 0, 5, 0, 0, 0), RK4 steps of dt = 0.01 s for 10 s, the homework's wind added after each
step (``v += dt * wind(x, y)``). The trackers follow the P3 plan (N = 50, Euler, tf = 8.53 s;
after tf they hold the goal hover):

- open loop: the plan's thrusts;
- GS-LQR, ``schedule="nearest"`` (the homework's rule): one continuous LQR gain per plan
  node, the node nearest to the state. Simulated finer than the plan it locks onto the
  start node and stays at the start hover (final error about 10; see `GainScheduledLQR`);
- GS-LQR, ``schedule="time"``: the node of the current time;
- TVLQR: the Riccati differential equation along the plan, with the homework's weights
  ``Q = 100 diag(1, .1, 1, .1, .1, .1)``, ``R = I``, and as terminal weight the goal
  hover's infinite-horizon LQR solution (so that the gain after tf is that LQR's);
- dLQR (time): GS-LQR's time schedule with discrete-time gains, `LQR(discrete=True)` at
  each plan node on the exact discretization at the plant's dt (weights ``Q dt``, ``R dt``,
  the discrete counterpart of the continuous cost);
- MPC: re-plans every 0.1 s over 2 s (N = 20 RK4 steps) with the obstacle margin (3 m plus
  0.1 m, `ocpkit.bench.mpc_reference`) and the thrust bounds in the problem, warm-started by
  the shifted last plan, knowing the wind where the vehicle is: two OCP parameters set
  before each re-plan (``mpc.set_parameter``, nothing rebuilt), held over the horizon.

Printed: a table of the final error, the closest approach to the obstacle's centre (the
plan keeps 3 m) and the median time per control update (a call of the trackers, a re-plan
of the MPC); figures of the paths and of the MPC's
step times. Reference from the homework: GS-LQR (lockstep Euler, dt = h) ends 0.875 from
the goal with a closest approach of 2.671 m.

Run: ``python examples/06_quadrotor_mpc.py [--out DIR] [--solver ipopt|fatrop|sqpmethod]
[--jit]`` (``--jit`` compiles the MPC's functions with the C compiler: what a real-time user
runs, see ``benchmarks/mpc.py``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from _common import output_dir, parse, parser, save_figure

from ocpkit.bench.mpc_reference import P3_GOAL, p3_mpc, run_p3_mpc
from ocpkit.bench.reference import P3_OBSTACLE, p3_guess, p3_ocp
from ocpkit.controllers import LQR, TVLQR, GainScheduledLQR
from ocpkit.dynamics import WindField
from ocpkit.ocp import MultipleShooting
from ocpkit.plotting import plot_quadrotor_paths

NAME = "06_quadrotor_mpc"
GOAL = np.array(P3_GOAL)
CENTRE = P3_OBSTACLE[:2]
MARGIN = P3_OBSTACLE[2]
DT, STEPS = 0.01, 1000
Q = 100.0 * np.diag([1.0, 0.1, 1.0, 0.1, 0.1, 0.1])
R = np.eye(2)


class Timed:
    """A controller that records the wall time of each of its calls [s]."""

    def __init__(self, controller: Any) -> None:
        self.controller = controller
        self.vectorized = getattr(controller, "vectorized", False)
        self.times: list[float] = []
        if hasattr(controller, "reset"):
            self.reset = self._reset

    def _reset(self) -> None:
        self.times = []
        self.controller.reset()

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        u = self.controller(t, x)
        self.times.append(time.perf_counter() - t0)
        return u


class ScheduledDLQR:
    """One discrete-time LQR per plan node (`LQR(discrete=True)`), the node of the time."""

    vectorized = True

    def __init__(self, model, plan, Q: np.ndarray, R: np.ndarray, dt: float) -> None:
        u = np.vstack([plan.u, plan.u[-1:]])  # the final node takes the last control
        self.laws = [LQR(model, plan.x[i], u[i], Q * dt, R * dt, discrete=True, dt=dt)
                     for i in range(plan.N + 1)]
        self.t = plan.t

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        j = int(np.clip(np.searchsorted(self.t, t + 1e-9, side="right") - 1, 0, len(self.laws) - 1))
        return self.laws[j](t, x)


def _held_plan(plan, steps: int, dt: float) -> np.ndarray:
    """The plan's thrusts sampled every `dt`, the last one held after tf."""
    k = np.minimum((np.arange(steps) * dt / (plan.tf / plan.N)).astype(int), plan.N - 1)
    return plan.u[k]


def main(argv: Sequence[str] | None = None) -> dict:
    """Run the example; return the table's rows and the figures' paths."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--solver", choices=["ipopt", "fatrop", "sqpmethod"], default="ipopt",
                   help="MPC solver (sqpmethod: real-time iterations with qrqp)")
    p.add_argument("--jit", action="store_true", help="compile the MPC's functions (needs cc)")
    args = parse(p, argv)
    folder = output_dir(NAME, args.out)
    wind = WindField.homework()
    plan = p3_ocp().solve(MultipleShooting(N=50, integrator="euler"), guess=p3_guess())
    plan.raise_for_status()
    quad = plan.model

    if args.solver == "sqpmethod":
        mpc = p3_mpc("sqpmethod", {"qpsol": "qrqp"}, wind=wind, real_time=True,
                     cold_solver="ipopt", jit=args.jit)
    else:
        mpc = p3_mpc(args.solver, wind=wind, jit=args.jit)
    controllers = {
        "open loop": None,
        "GS-LQR (nearest)": GainScheduledLQR(quad, plan, Q, R, schedule="nearest"),
        "GS-LQR (time)": GainScheduledLQR(quad, plan, Q, R, schedule="time"),
        "TVLQR": TVLQR(quad, plan, Q, R, Qf=LQR(quad, GOAL, [quad.hover_thrust] * 2, Q, R).S),
        "dLQR (time)": ScheduledDLQR(quad, plan, Q, R, DT),
        f"MPC ({args.solver})": mpc,
    }
    sims, rows = {}, []
    for label, c in controllers.items():
        timed = None if c is None else Timed(c)
        law = _held_plan(plan, STEPS, DT) if c is None else timed
        sims[label] = sim = run_p3_mpc(law, steps=STEPS, dt=DT, wind=wind)
        dist = sim.distance_to(CENTRE)
        rows.append({
            "controller": label,
            "final_error": float(np.linalg.norm(sim.final - GOAL)),
            "closest_approach": float(dist.min()),
            "margin_kept": bool(dist.min() >= MARGIN),
            "median_call_ms": (float("nan") if timed is None
                               else 1e3 * float(np.median(timed.times))),
        })
        if c is mpc:  # the MPC's work is in its re-plans, every 0.1 s; the calls between hold
            rows[-1]["median_call_ms"] = 1e3 * float(np.median(mpc.mpc.step_times))
    m = mpc.mpc
    steps = 1e3 * m.step_times
    mpc_numbers = {"replans": int(steps.size), "failures": len(m.failures),
                   "median_ms": float(np.median(steps)),
                   "p95_ms": float(np.percentile(steps, 95)), "max_ms": float(steps.max()),
                   "median_iterations": float(np.median([s.iterations for s in m.stats[1:]]))}

    figures = []
    paths = plot_quadrotor_paths(
        {"nominal plan": plan, "open loop": sims["open loop"],
         "GS-LQR (time)": sims["GS-LQR (time)"], "TVLQR": sims["TVLQR"],
         f"MPC ({args.solver})": sims[f"MPC ({args.solver})"]},
        obstacle=(*CENTRE, 1.5), margin=MARGIN, wind=wind, half_length=quad.params["l"],
        every=100, goal=GOAL[[0, 2]], dashed=["nominal plan"],
        title="P3 in the wind: open loop, GS-LQR, TVLQR and MPC (RK4, dt = 0.01 s)")
    paths.axes[0].set(xlabel="x [m]", ylabel="y [m]")
    figures.append(str(save_figure(paths, folder, "paths.png")))
    figures.append(str(save_figure(_step_time_figure(steps, args.solver), folder,
                                   "mpc_step_times.png")))

    print(f"plan: tf = {plan.tf:.4f} s, cost = {plan.cost:.4f}; plant: RK4, dt = {DT} s, "
          f"{STEPS * DT:g} s, homework wind")
    print(f"{'controller':<20} {'final error':>12} {'closest [m]':>12} {'margin 3 m':>11} "
          f"{'ms / update':>12}")
    for r in rows:
        print(f"{r['controller']:<20} {r['final_error']:>12.4f} {r['closest_approach']:>12.4f} "
              f"{'kept' if r['margin_kept'] else 'broken':>11} {r['median_call_ms']:>12.3f}")
    print(f"MPC re-plans: {mpc_numbers['replans']}, failed {mpc_numbers['failures']}; "
          f"step time median {mpc_numbers['median_ms']:.3f} ms, 95th percentile "
          f"{mpc_numbers['p95_ms']:.3f} ms, max {mpc_numbers['max_ms']:.3f} ms "
          f"(first, cold, included); median iterations {mpc_numbers['median_iterations']:g}")
    print("GS-LQR (nearest) locks onto the start node when simulated finer than the plan "
          "(homework: lockstep Euler at dt = h, final error 0.875)")
    print("figures: " + ", ".join(figures))
    return {"rows": rows, "mpc": mpc_numbers, "figures": figures, "plan_tf": float(plan.tf)}


def _step_time_figure(steps_ms: np.ndarray, solver: str):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.5), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(np.arange(steps_ms.size) * 0.1, steps_ms, ".-", lw=0.8, label="re-plan")
    ax1.axhline(np.median(steps_ms), color="tab:red", ls="--", lw=1, label="median")
    ax1.set(xlabel="time [s]", ylabel="step time [ms]", yscale="log",
            title=f"MPC ({solver}) re-plan times")
    ax1.legend()
    ax2.hist(steps_ms, bins=30, color="tab:blue", label="re-plans")
    ax2.axvline(np.percentile(steps_ms, 95), color="tab:orange", ls=":", label="95th percentile")
    ax2.set(xlabel="step time [ms]", ylabel="count [-]", title="distribution")
    ax2.legend()
    return fig


if __name__ == "__main__":
    main(__import__("sys").argv[1:])
