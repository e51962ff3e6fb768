"""Monte-Carlo rollouts: `ocpkit.dynamics.rollout` against the homework's per-rollout loop.

For each model (unicycle, planar quadrotor), R rollouts x K forward-Euler steps with
additive state noise, measured in one run (medians of ``--repeats``):

- ``ocpkit rollout``: all rollouts advance together, one numpy evaluation of the step per
  time step (the SX step translated to numpy ufuncs, see ``ocpkit/dynamics/vectorized.py``);
- ``casadi map per step``: the same, but each step is one call of ``F.map(R)`` on
  (nx, R) matrices (the numpy <-> DM conversion dominates);
- ``loop, casadi F(x, u)``: the homework's way: for each rollout, for each step, call the
  discretized CasADi function on one state;
- ``loop, numpy step``: the same loop with a hand-written numpy step.

The loops are timed on ``--loop-rollouts`` rollouts and scaled linearly to R (the output
says so); every step costs the same, so the scaling is exact up to timer noise.

Run: ``python benchmarks/rollouts.py [--repeats 3] [--rollouts 1000] [--steps 1000]
[--loop-rollouts 20] [--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)  # before numpy loads OpenBLAS

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402

from ocpkit.dynamics import PlanarQuadrotor, Unicycle, rollout  # noqa: E402

DT = 0.01


def _unicycle_numpy(x, u, dt):
    return x + dt * np.array([u[0] * np.cos(x[2]), u[0] * np.sin(x[2]), u[1]])


def _quadrotor_numpy(params):
    g, m, arm, Iyy, cdv, cdp = (params[k] for k in ("g", "m", "l", "Iyy", "Cd_v", "Cd_phi"))

    def step(x, u, dt):
        T_ = u[0] + u[1]
        return x + dt * np.array([
            x[1], (-T_ * np.sin(x[4]) - cdv * x[1]) / m, x[3],
            (T_ * np.cos(x[4]) - cdv * x[3]) / m - g, x[5],
            ((u[1] - u[0]) * arm - cdp * x[5]) / Iyy,
        ])

    return step


def cases(steps: int):
    """(name, model, x0, controls (K, nu), noise std, numpy step) per benchmarked model."""
    s = np.sin(np.linspace(0, 2 * np.pi, steps))
    uni = Unicycle()
    quad = PlanarQuadrotor()
    h = quad.hover_thrust
    return [
        ("unicycle", uni, np.zeros(3), np.column_stack([np.ones(steps), s]),
         np.array([0.01, 0.01, 0.001]), _unicycle_numpy),
        ("planar quadrotor", quad, np.array([0, 0, 5.0, 0, 0, 0]),
         np.column_stack([h * (1 + 0.01 * s), h * (1 - 0.01 * s)]),
         np.array([0.01, 0.001, 0.01, 0.001, 0.001, 0.001]), _quadrotor_numpy(quad.params)),
    ]


def loop_casadi(model, x0, u, noise):
    """The homework's loop: per rollout, per step, one call of the discretized function."""
    F = model.discretize(DT)
    out = np.empty((noise.shape[0], model.nx))
    for r in range(noise.shape[0]):
        x = x0
        for k in range(u.shape[0]):
            x = np.asarray(F(x, u[k])).ravel() + noise[r, k]
        out[r] = x
    return out


def loop_numpy(step, x0, u, noise):
    """The same loop with a hand-written numpy step."""
    out = np.empty((noise.shape[0], x0.size))
    for r in range(noise.shape[0]):
        x = x0
        for k in range(u.shape[0]):
            x = step(x, u[k], DT) + noise[r, k]
        out[r] = x
    return out


def casadi_map(model, x0, u, noise):
    """All rollouts per step through ``F.map(R)`` on (nx, R) matrices."""
    R = noise.shape[0]
    Fm = model.step_function("euler").map(R)
    X = np.tile(x0[:, None], (1, R))
    p, d = model.param_values, np.zeros((model.nd, R))
    for k in range(u.shape[0]):
        X = np.asarray(Fm(X, u[k], DT, p, d)) + noise[:, k].T
    return X.T


def run(repeats: int, R: int, K: int, loop_R: int) -> list[dict]:
    rows = []
    for name, model, x0, u, std, np_step in cases(K):
        noise = np.random.default_rng(0).standard_normal((R, K, model.nx)) * std
        sub = noise[:loop_R]

        def vectorized():
            return rollout(model, x0, u, DT, n_rollouts=R, noise=noise).final

        t_vec, final = T.repeat(vectorized, repeats)
        t_map, final_map = T.repeat(lambda: casadi_map(model, x0, u, noise), repeats)
        t_loop, final_loop = T.repeat(lambda: loop_casadi(model, x0, u, sub), repeats)
        t_np, final_np = T.repeat(lambda: loop_numpy(np_step, x0, u, sub), repeats)
        scale = R / loop_R
        agree = max(np.abs(final[:loop_R] - final_loop).max(),
                    np.abs(final - final_map).max(), np.abs(final[:loop_R] - final_np).max())
        rows.append({
            "model": name, "rollouts": R, "steps": K, "loop_rollouts": loop_R,
            "vectorized_s": T.median(t_vec), "casadi_map_s": T.median(t_map),
            "loop_casadi_s": T.median(t_loop) * scale, "loop_numpy_s": T.median(t_np) * scale,
            "max_abs_difference": float(agree),
        })
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--rollouts", type=int, default=1000)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--loop-rollouts", type=int, default=20,
                   help="rollouts the loops are timed on (scaled linearly to --rollouts)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    loop_R = min(args.loop_rollouts, args.rollouts)
    rows = run(args.repeats, args.rollouts, args.steps, loop_R)
    if args.json:
        print(json.dumps({"blas": T.blas_report(), "repeats": args.repeats, "rows": rows}))
        return rows
    print(f"{args.rollouts} rollouts x {args.steps} Euler steps, medians of {args.repeats} "
          f"repeats; {T.blas_report()}")
    if loop_R < args.rollouts:
        print(f"loops timed on {loop_R} rollouts and scaled linearly to {args.rollouts}")
    table = []
    for r in rows:
        ref = r["vectorized_s"]
        table += [
            [r["model"], "ocpkit rollout (numpy, vectorized)", T.fmt_time(ref), "1x"],
            [r["model"], "casadi F.map(R) per step", T.fmt_time(r["casadi_map_s"]),
             T.ratio(r["casadi_map_s"], ref)],
            [r["model"], "homework loop, casadi F(x, u)", T.fmt_time(r["loop_casadi_s"]),
             T.ratio(r["loop_casadi_s"], ref)],
            [r["model"], "loop, numpy step", T.fmt_time(r["loop_numpy_s"]),
             T.ratio(r["loop_numpy_s"], ref)],
        ]
    print(T.format_table(["model", "approach", "time", "vs ocpkit"], table))
    worst = max(r["max_abs_difference"] for r in rows)
    print(f"all approaches agree on the final states to {worst:.1e}")
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
