"""P2, part 2: Monte-Carlo rollouts of the planar double integrator, with and without
clipping the accelerations to the 0.5 m/s^2 limit.

10 rollouts x 100 Euler steps of 0.01 s from rest at the origin, ax_k = sin(...)_k,
ay_k = cos(...)_k over linspace(0, 2 pi, 100); additive state noise of standard deviation
(0.01, 0.01, 0.001, 0.001) from numpy's legacy ``RandomState(seed)`` (per rollout, then per
step). Prints the noise-free final states (both clipping choices) and the mean and standard
deviation of the noisy final states; saves figures.

Run: ``python examples/02_double_integrator_rollouts.py [--out DIR] [--rollouts R] [--seed S]``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
from _common import output_dir, parse, parser, print_final_states, save_figure

from ocpkit.dynamics import DoubleIntegrator, rollout
from ocpkit.plotting import plot_controls, plot_rollout_paths, plot_rollouts

NAME = "02_double_integrator_rollouts"
DT = 0.01
STEPS = 100
NOISE_STD = (0.01, 0.01, 0.001, 0.001)


def controls(steps: int = STEPS) -> np.ndarray:
    """The homework's accelerations, shape (steps, 2): (sin, cos) over one period."""
    s = np.linspace(0, 2 * np.pi, steps)
    return np.column_stack([np.sin(s), np.cos(s)])


def main(argv: Sequence[str] | None = None) -> dict:
    """Run the example; return its key numbers (final states per clipping choice)."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--rollouts", type=int, default=10, help="number of noisy rollouts")
    p.add_argument("--seed", type=int, default=0, help="legacy numpy seed of the noise")
    args = parse(p, argv)
    folder = output_dir(NAME, args.out)

    model = DoubleIntegrator(a_max=0.5)
    u = controls()
    x0 = np.zeros(4)
    result: dict = {"n_rollouts": args.rollouts, "figures": []}
    np.set_printoptions(precision=5, suppress=True)
    for clip in (False, True):
        tag = "clipped" if clip else "unclipped"
        nominal = rollout(model, x0, u, DT, clip=clip)
        noisy = rollout(model, x0, u, DT, n_rollouts=args.rollouts, noise_std=NOISE_STD,
                        rng=np.random.RandomState(args.seed), clip=clip)
        final = noisy.final
        result[tag] = {
            "noise_free_final": nominal.final[0].tolist(),
            "final_mean": final.mean(axis=0).tolist(),
            "final_std": final.std(axis=0).tolist(),
        }
        label = "clipped to +-0.5" if clip else "not clipped"
        figs = {
            f"controls_{tag}.png": plot_controls(
                nominal.t, nominal.u[0], model.control_names,
                bounds=model.control_bounds, title=f"accelerations, {label}",
                bound_label="a_max bound" if clip else "a_max bound (not applied)"),
            f"states_{tag}.png": plot_rollouts(
                noisy, nominal=nominal, title=f"double integrator, {label}"),
            f"paths_{tag}.png": plot_rollout_paths(
                noisy, "x", "y", nominal=nominal, title=f"paths, {label}"),
        }
        result["figures"] += [str(save_figure(f, folder, n)) for n, f in figs.items()]
        print_final_states(f"[{label}] ", "x, y, vx, vy", nominal.final[0], final,
                           args.rollouts, f"seed {args.seed}")
    print(f"figures in {folder}")
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
