"""P2, part 1: Monte-Carlo rollouts of the TurtleBot (unicycle) with process noise.

10 rollouts x 100 Euler steps of 0.01 s from (0, 0, 0) with v = 1 and
om_k = sin(linspace(0, 2 pi, 100))_k; additive state noise of standard deviation
(0.01, 0.01, 0.001) after each step, drawn from numpy's legacy ``RandomState(0)`` in the
homework's order (per rollout, then per step). Prints the noise-free final state and the
mean and standard deviation of the noisy final states; saves figures of the controls, the
states over time and the paths.

Run: ``python examples/01_turtlebot_rollouts.py [--out DIR] [--rollouts R] [--seed S]``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
from _common import output_dir, parse, parser, print_final_states, save_figure

from ocpkit.dynamics import Unicycle, rollout
from ocpkit.plotting import plot_controls, plot_rollout_paths, plot_rollouts

NAME = "01_turtlebot_rollouts"
DT = 0.01
STEPS = 100
NOISE_STD = (0.01, 0.01, 0.001)


def controls(steps: int = STEPS) -> np.ndarray:
    """The homework's open-loop controls, shape (steps, 2): v = 1, om = sin(...)."""
    return np.column_stack([np.ones(steps), np.sin(np.linspace(0, 2 * np.pi, steps))])


def main(argv: Sequence[str] | None = None) -> dict:
    """Run the example; return its key numbers (final states, figure paths)."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--rollouts", type=int, default=10, help="number of noisy rollouts")
    p.add_argument("--seed", type=int, default=0, help="legacy numpy seed of the noise")
    args = parse(p, argv)
    folder = output_dir(NAME, args.out)

    model = Unicycle()
    u = controls()
    nominal = rollout(model, [0, 0, 0], u, DT)
    noisy = rollout(model, [0, 0, 0], u, DT, n_rollouts=args.rollouts, noise_std=NOISE_STD,
                    rng=np.random.RandomState(args.seed))
    final = noisy.final
    result = {
        "noise_free_final": nominal.final[0].tolist(),
        "final_mean": final.mean(axis=0).tolist(),
        "final_std": final.std(axis=0).tolist(),
        "n_rollouts": args.rollouts,
        "figures": [],
    }

    figs = {
        "controls.png": plot_controls(nominal.t, u, model.control_names,
                                      title="TurtleBot controls"),
        "states.png": plot_rollouts(noisy, nominal=nominal,
                                    title=f"TurtleBot: {args.rollouts} noisy rollouts"),
        "paths.png": plot_rollout_paths(noisy, "x", "y", nominal=nominal,
                                        title="TurtleBot paths"),
    }
    result["figures"] = [str(save_figure(f, folder, n)) for n, f in figs.items()]

    np.set_printoptions(precision=5, suppress=True)
    print_final_states("", "x, y, th", nominal.final[0], final, args.rollouts,
                       f"seed {args.seed}, legacy order")
    print(f"figures in {folder}")
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
