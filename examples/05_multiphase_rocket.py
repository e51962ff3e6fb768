"""A sounding rocket's burn and coast: two phases, two models, one NLP (`Trajectory`).

A 100 kg vertical rocket with quadratic drag must reach an apex of 1000 m (climb speed 0
there) with as much mass left as possible. Phase 0 (burn): the engine runs, thrust
F in [500, 2000] N (it cannot throttle below 25 %), m' = -F / ve. Phase 1 (coast): the
engine is off and an air brake b in [0, 1] may add drag. Both durations are free; the
junction (engine cut-off) is where the states are continuous. The burn phase is
transcribed by direct collocation, the coast by multiple shooting (RK4).

The optimum burns at full thrust and coasts with the brake shut: a cut-off about 9.3 s
after lift-off and about 9.28 kg of propellant. It prints the numbers, checks the apex by
re-simulating the coast from the cut-off state, and saves the figure.

Run: ``python examples/05_multiphase_rocket.py [--out DIR] [--N 30]``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import output_dir, parse, parser, save_figure  # noqa: E402

from ocpkit.dynamics import Model  # noqa: E402
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting, Trajectory  # noqa: E402
from ocpkit.phase_plots import plot_trajectory  # noqa: E402

G, DRAG, VE, BRAKE = 9.81, 0.002, 2000.0, 0.02  # m/s², kg/m, m/s (exhaust speed), kg/m
APEX, M0 = 1000.0, 100.0  # m, kg
UNITS = {"h": "m", "v": "m/s", "m": "kg", "F": "N", "b": "-"}


def rocket_phases() -> tuple[OCP, OCP]:
    """The burn and the coast phase."""
    burn_model = Model(
        states=["h", "v", "m"], controls=["F"], params={"g": G, "k": DRAG, "ve": VE},
        ode=lambda x, u, p: [x["v"],
                             u["F"] / x["m"] - p["g"] - p["k"] * x["v"] ** 2 / x["m"],
                             -u["F"] / p["ve"]],
        control_bounds={"F": (500.0, 2000.0)}, name="rocket_burn")
    coast_model = Model(
        states=["h", "v", "m"], controls=["b"], params={"g": G, "k": DRAG, "kb": BRAKE},
        ode=lambda x, u, p: [x["v"],
                             -p["g"] - (p["k"] + p["kb"] * u["b"]) * x["v"] ** 2 / x["m"],
                             0.0],
        control_bounds={"b": (0.0, 1.0)}, name="rocket_coast")
    burn = OCP(burn_model, horizon=FreeTime(guess=5.0, lower=0.5, upper=60.0))
    burn.initial_state([0.0, 0.0, M0])
    burn.bound_state("m", 20.0, M0)
    burn.minimize(terminal=lambda xf, tf: -xf["m"])  # the mass left at cut-off
    coast = OCP(coast_model, horizon=FreeTime(guess=10.0, lower=0.5, upper=60.0))
    coast.bound_state("m", 20.0, M0)
    coast.final_state(h=APEX, v=0.0)
    coast.minimize(running=lambda x, u: 1e-3 * u["b"] ** 2)  # a brake that is not needed
    return burn, coast


def main(argv: list[str] | None = None) -> dict:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--N", type=int, default=30)
    args = parse(p, argv)
    out = output_dir("05_multiphase_rocket", args.out)
    burn, coast = rocket_phases()
    traj = Trajectory([burn, coast], names=["burn", "coast"])
    tr = [DirectCollocation(N=args.N), MultipleShooting(N=args.N, integrator="rk4")]
    tsol = traj.solve(tr, solver_options={"ipopt.print_level": 0, "print_time": False})
    tsol.raise_for_status()
    b, c = tsol.phases
    propellant = M0 - float(b.state("m")[-1])
    apex_sim = float(c.resimulate(method="rk4", refine=20).x[-1, 0])
    res = {
        "cutoff_time": float(b.tf), "apex_time": tsol.tf, "propellant": propellant,
        "cutoff_h": float(b.state("h")[-1]), "cutoff_v": float(b.state("v")[-1]),
        "apex": float(c.state("h")[-1]), "apex_resimulated": apex_sim,
        "mean_thrust": float(b.control("F").mean()), "max_brake": float(c.control("b").max()),
        "iterations": tsol.stats.iterations, "solve_ms": 1e3 * tsol.stats.solve_time,
        "build_ms": 1e3 * tsol.stats.build_time,
    }
    print(f"engine cut-off at t = {res['cutoff_time']:.3f} s, h = {res['cutoff_h']:.1f} m, "
          f"v = {res['cutoff_v']:.2f} m/s")
    print(f"apex h = {res['apex']:.3f} m at t = {res['apex_time']:.3f} s "
          f"(re-simulated coast: {apex_sim:.3f} m)")
    print(f"propellant {propellant:.3f} kg; mean thrust {res['mean_thrust']:.0f} N; "
          f"largest brake setting {res['max_brake']:.4f}")
    print(f"one NLP: {tsol.stats.n_variables} variables, {tsol.stats.n_constraints} rows; "
          f"{res['iterations']} IPOPT iterations, build {res['build_ms']:.0f} ms, "
          f"solve {res['solve_ms']:.0f} ms")
    fig = plot_trajectory(tsol, phase_names=["burn", "coast"], units=UNITS,
                          title="Sounding rocket: burn (collocation) then coast (shooting)")
    res["figure"] = str(save_figure(fig, out, "rocket_burn_coast.png"))
    print(f"figure: {res['figure']}")
    return res


if __name__ == "__main__":
    main(sys.argv[1:])
