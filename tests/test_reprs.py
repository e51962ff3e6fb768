"""Result objects print one short line: sizes, time span, key numbers; never whole arrays."""

import numpy as np
import pytest

from ocpkit.controllers import LQR, simulate
from ocpkit.dynamics import DoubleIntegrator, Unicycle, rollout


def test_simulation_repr():
    di = DoubleIntegrator()
    lqr = LQR(di, np.zeros(4), np.zeros(2), np.eye(4), np.eye(2))
    sim = simulate(di, lqr, [0.5, 0.0, 0.0, 0.0], 0.01, 1000)
    text = repr(sim)
    assert text.startswith("Simulation(steps=1000, t=[0, 10] s, states=(x, y, vx, vy), final=[")
    assert len(text) < 160 and "\n" not in text
    assert str(sim) == text


def test_rollout_repr():
    K = 100
    u = np.column_stack([np.ones(K), np.sin(np.linspace(0, 2 * np.pi, K))])
    ro = rollout(Unicycle(), [0, 0, 0], u, dt=0.01, n_rollouts=10,
                 noise_std=[0.01, 0.01, 0.001], rng=np.random.RandomState(0))
    text = repr(ro)
    # the README's numbers: the mean final state of the homework's rollouts
    assert text == "Rollout(n_rollouts=10, steps=100, t=[0, 1] s, states=(x, y, th), " \
                   "final mean=[0.9774, 0.1166, -0.00432])"


def test_resimulation_and_solution_repr():
    from ocpkit.bench.reference import p1_guess, p1_ocp
    from ocpkit.ocp import MultipleShooting

    sol = p1_ocp(1.0).solve(MultipleShooting(N=50, integrator="euler"), guess=p1_guess("right"))
    assert repr(sol).startswith("Solution(success, tf=14.652, cost=19.0729")
    res = sol.resimulate("cvodes")
    text = repr(res)
    assert text.startswith("Resimulation(cvodes, refine=10, t=[0, 14.65] s, node_error=")
    assert "max_path_violation=" in text and len(text) < 160
    assert res.node_error == pytest.approx(float(text.split("node_error=")[1].split(",")[0]),
                                           rel=1e-2)
