"""Multiple shooting on reference problem P1: the spec's optima, feasibility, re-solves."""

import numpy as np
import pytest

from ocpkit.bench.reference import p1_guess
from ocpkit.ocp import FreeTime, MultipleShooting, Solution

from .conftest import GOAL, START, build_p1

# Spec P1, N = 50, Euler: (alpha, right/SE tf, J, left/NW tf, J)
P1_REFERENCE = [
    (0.1, 25.0455, 5.00910, 24.9656, 4.99312),
    (1.0, 14.6520, 19.07290, 14.5959, 18.96773),
    (10.0, 14.4681, 149.59935, 14.4128, 148.99690),
]


def _check_feasible(sol):
    d2 = (sol.state("x") - 2.5) ** 2 + (sol.state("y") - 2.5) ** 2
    assert np.all(d2 >= 0.4**2 - 1e-6)
    assert np.all(sol.control("v") >= 0.01 - 1e-8) and np.all(sol.control("v") <= 0.5 + 1e-8)
    assert np.all(np.abs(sol.control("om")) <= 1 + 1e-8)
    np.testing.assert_allclose(sol.x[0], START, atol=1e-8)
    np.testing.assert_allclose(sol.x[-1], GOAL, atol=1e-8)
    # Euler continuity holds at every interval.
    h = sol.tf / sol.N
    th, v, om = sol.x[:-1, 2], sol.u[:, 0], sol.u[:, 1]
    pred = sol.x[:-1] + h * np.column_stack([v * np.cos(th), v * np.sin(th), om])
    np.testing.assert_allclose(sol.x[1:], pred, atol=1e-7)


@pytest.mark.parametrize("alpha, tf_r, J_r, tf_l, J_l", P1_REFERENCE)
@pytest.mark.parametrize("side", ["right", "left"])
def test_p1_both_passages_match_spec(alpha, tf_r, J_r, tf_l, J_l, side):
    ocp = build_p1(alpha)
    sol = ocp.solve(MultipleShooting(N=50, integrator="euler"), guess=p1_guess(side))
    assert sol.success, sol.message
    tf_ref, J_ref = (tf_r, J_r) if side == "right" else (tf_l, J_l)
    assert sol.tf == pytest.approx(tf_ref, rel=1e-3)
    assert sol.cost == pytest.approx(J_ref, rel=1e-4)
    passes_right = sol.state("x")[25] > sol.state("y")[25]
    assert passes_right == (side == "right")
    _check_feasible(sol)


@pytest.mark.parametrize("alpha, tf_r, J_r", [row[:3] for row in P1_REFERENCE])
def test_default_guess_is_robust_and_finds_the_published_passage(alpha, tf_r, J_r):
    # The straight line puts node 25 on the obstacle centre; the default guess projects
    # violating nodes off the obstacle, to the right of the line: the published optimum.
    sol = build_p1(alpha).solve(MultipleShooting(N=50, integrator="euler"))
    assert sol.success
    assert sol.tf == pytest.approx(tf_r, rel=1e-3)
    assert sol.cost == pytest.approx(J_r, rel=1e-4)
    _check_feasible(sol)


def test_default_guess_moves_the_singular_node_off_the_centre(p1):
    tr = MultipleShooting(N=50, integrator="euler")
    nlp = p1.build(tr)
    guess = p1._repair_guess(p1.default_guess(), nlp.spec, tr.tau)
    xs = guess.X(tr.tau)
    d2 = (xs[:, 0] - 2.5) ** 2 + (xs[:, 1] - 2.5) ** 2
    assert np.all(d2 >= 0.4**2 - 1e-9)
    assert xs[25, 0] > xs[25, 1]  # moved to the right (south-east) side


def test_set_parameter_resolves_without_rebuilding(p1):
    tr = MultipleShooting(N=50, integrator="euler")
    first = p1.solve(tr)
    assert first.stats.build_time > 0
    assert p1.n_builds == 1
    p1.set_parameter("alpha", 10.0)
    # An equal transcription object hits the cache.
    again = p1.solve(MultipleShooting(N=50, integrator="euler"))
    assert p1.n_builds == 1
    assert again.stats.build_time == 0.0
    assert again.tf == pytest.approx(14.4681, rel=1e-3)
    assert again.params["alpha"] == pytest.approx([10.0])


def test_warm_start_takes_fewer_iterations_than_cold(p1):
    tr = MultipleShooting(N=50, integrator="euler")
    base = p1.solve(tr)
    p1.set_parameter("alpha", 1.2)
    cold = p1.solve(tr)
    warm = p1.solve(tr, guess=base)
    assert cold.success and warm.success
    assert warm.cost == pytest.approx(cold.cost, rel=1e-7)
    assert warm.stats.iterations < cold.stats.iterations


def test_structure_change_rebuilds(p1):
    p1.solve(MultipleShooting(N=20, integrator="euler"))
    p1.subject_to_path(lambda x, u: x["y"] <= 10.0)
    p1.solve(MultipleShooting(N=20, integrator="euler"))
    assert p1.n_builds == 2
    p1.initial_state([0.0, 0.1, np.pi / 2])  # same fixed states, new values: no rebuild
    sol = p1.solve(MultipleShooting(N=20, integrator="euler"))
    assert p1.n_builds == 2
    assert sol.x[0, 1] == pytest.approx(0.1)


def test_rk4_and_substeps_converge_towards_the_continuous_optimum():
    # Spec: with RK4 both passages cost the same and tf -> 14.618 for alpha = 1.
    ocp = build_p1(1.0)
    right = ocp.solve(MultipleShooting(N=50, integrator="rk4"), guess=p1_guess("right"))
    left = ocp.solve(MultipleShooting(N=50, integrator="rk4"), guess=p1_guess("left"))
    assert right.success and left.success
    assert right.cost == pytest.approx(left.cost, rel=1e-4)
    assert right.tf == pytest.approx(14.618, rel=2e-3)


def test_fixed_time_and_state_bound(p1):
    ocp = build_p1(1.0, horizon=16.0)
    ocp.bound_state("y", -1.0, 10.0)
    sol = ocp.solve(MultipleShooting(N=40, integrator="euler"))
    assert sol.success
    assert sol.tf == 16.0
    np.testing.assert_allclose(sol.t, np.linspace(0, 16, 41))


def test_free_time_bounds_hold():
    ocp = build_p1(1.0, horizon=FreeTime(guess=20.0, lower=15.0, upper=30.0))
    sol = ocp.solve(MultipleShooting(N=50, integrator="euler"))
    assert sol.success
    assert sol.tf == pytest.approx(15.0, abs=1e-6)  # the unconstrained optimum is 14.65


def test_nonuniform_mesh():
    mesh = np.r_[np.full(25, 0.6 / 25), np.full(25, 0.4 / 25)]
    sol = build_p1().solve(MultipleShooting(N=50, mesh=mesh, integrator="euler"))
    assert sol.success
    np.testing.assert_allclose(np.diff(sol.t)[:25], 0.6 / 25 * sol.tf)
    np.testing.assert_allclose(np.diff(sol.t)[25:], 0.4 / 25 * sol.tf)


def test_solution_accessors_and_shape_rules(p1):
    sol = p1.solve(MultipleShooting(N=50, integrator="euler"))
    assert sol.t.shape == (51,) and sol.x.shape == (51, 3) and sol.u.shape == (50, 2)
    assert sol.x_at(0.0).shape == (3,)
    assert sol.x_at([0.0, 1.0, 2.0]).shape == (3, 3)
    np.testing.assert_allclose(sol.x_at(sol.t[7]), sol.x[7])
    mid = 0.5 * (sol.t[3] + sol.t[4])
    np.testing.assert_allclose(sol.x_at(mid), 0.5 * (sol.x[3] + sol.x[4]))
    np.testing.assert_allclose(sol.u_at(mid), sol.u[3])
    np.testing.assert_allclose(sol.u_at(sol.tf), sol.u[-1])
    assert sol.u_at(np.array([0.0, sol.tf])).shape == (2, 2)
    np.testing.assert_array_equal(sol.state("y"), sol.x[:, 1])
    np.testing.assert_array_equal(sol.control("om"), sol.u[:, 1])
    s = sol.stats
    assert s.n_variables == 51 * 3 + 50 * 2 + 1
    assert s.n_constraints == 50 * 3 + 3 + 51 + 3
    assert 0 < s.nnz_jacobian < s.n_variables * s.n_constraints
    assert s.nnz_hessian > 0 and s.max_violation < 1e-6
    assert sol.raise_for_status() is sol


def test_save_load_round_trip(p1, tmp_path):
    sol = p1.solve(MultipleShooting(N=30, integrator="euler"))
    path = sol.save(tmp_path / "p1")
    back = Solution.load(path)
    for name in ("t", "x", "u"):
        np.testing.assert_array_equal(getattr(back, name), getattr(sol, name))
    assert (back.tf, back.cost, back.success, back.status) == (
        sol.tf, sol.cost, sol.success, sol.status)
    assert back.stats == sol.stats
    assert back.state_names == sol.state_names
    # A loaded solution still warm-starts the same problem.
    again = p1.solve(MultipleShooting(N=30, integrator="euler"), guess=back)
    assert again.success and again.stats.iterations <= 3  # primal-dual warm start


def test_guess_from_another_mesh_and_functions(p1):
    coarse = p1.solve(MultipleShooting(N=25, integrator="euler"))
    fine = p1.solve(MultipleShooting(N=100, integrator="euler"), guess=coarse)
    assert fine.success
    f = p1.solve(MultipleShooting(N=50, integrator="euler"),
                 guess={"tf": 12.0, "x": lambda t: [0.4 * t, 0.4 * t, 1.57]})
    assert f.success and f.tf == pytest.approx(14.652, rel=1e-3)
    c = p1.solve(MultipleShooting(N=50, integrator="euler"), guess={"u": [0.3, 0.0]})
    assert c.success
