"""Warm starts across meshes: multipliers matched by label, fewer iterations, same optimum."""

import functools

import numpy as np
import pytest

from ocpkit.ocp import DirectCollocation, MultipleShooting
from ocpkit.ocp.nlp.duals import transfer_duals

from .conftest import build_p1


def _primal_only(sol, t):
    return {"x": sol.x_at(t), "u": sol.u_at(t[:-1]), "tf": sol.tf}


def test_transfer_onto_the_same_mesh_is_the_identity():
    ocp = build_p1()
    sol = ocp.solve(MultipleShooting(N=30, integrator="euler"))
    nlp = ocp.build(MultipleShooting(N=30, integrator="euler"))
    layout = nlp.dual_layout()
    lam_x, lam_g = transfer_duals(layout, sol._lam_x, sol._lam_g, layout)
    path = np.char.startswith(layout.row_family, "path constraint")
    assert path.sum() == 31  # the obstacle at every node
    np.testing.assert_allclose(lam_g[~path], sol._lam_g[~path], rtol=1e-12, atol=1e-15)
    assert np.all(lam_g[path] == 0.0)
    np.testing.assert_allclose(lam_x, sol._lam_x, rtol=1e-12, atol=1e-15)


def test_costate_interpolates_between_meshes():
    # Euler continuity multipliers approximate the costate, whatever the step: carried from
    # N = 50 to N = 100 they agree with N = 100's own multipliers to O(h).
    ocp = build_p1()
    coarse = ocp.solve(MultipleShooting(N=50, integrator="euler"))
    fine = ocp.solve(MultipleShooting(N=100, integrator="euler"))
    old, new = ocp.build(MultipleShooting(N=50,
                                          integrator="euler")), ocp.build(MultipleShooting(N=100,
                                                                                           integrator="euler"))
    lam_x, lam_g = transfer_duals(old.dual_layout(), coarse._lam_x, coarse._lam_g,
                                  new.dual_layout())
    rows = np.char.startswith(new.dual_layout().row_family, "continuity")
    scale = np.abs(fine._lam_g[rows]).max()
    assert np.abs(lam_g[rows] - fine._lam_g[rows]).max() < 0.15 * scale  # measured 0.077
    # Bound multipliers are densities times the step: halved with the step (0.079; 1.03
    # if they were carried unscaled).
    scale = np.abs(fine._lam_x).max()
    assert np.abs(lam_x - fine._lam_x).max() < 0.15 * scale


@pytest.mark.parametrize("method, coarse_N, fine_N", [
    (functools.partial(MultipleShooting, integrator="euler"), 25, 200),
    (functools.partial(MultipleShooting, integrator="euler"), 100, 50),
    # the obstacle at the nodes, as measured; with it at the collocation points (the
    # default since issue 12) the warm start takes 9 iterations against 11 from the primal
    (functools.partial(DirectCollocation, path_at="nodes"), 10, 40),
])
def test_other_mesh_warm_start_saves_iterations(method, coarse_N, fine_N):
    ocp = build_p1()
    coarse = ocp.solve(method(N=coarse_N))
    ref = ocp.solve(method(N=fine_N))
    primal = ocp.solve(method(N=fine_N), guess=_primal_only(coarse, ref.t / ref.tf * coarse.tf))
    warm = ocp.solve(method(N=fine_N), guess=coarse)
    assert warm.success and primal.success
    # measured: 8 / 16, 4 / 11, 4 / 10 iterations
    assert warm.stats.iterations <= 0.6 * primal.stats.iterations
    assert warm.cost == pytest.approx(ref.cost, rel=1e-7)
    assert warm.tf == pytest.approx(ref.tf, rel=1e-6)


def test_no_multipliers_from_another_problem_or_method():
    ocp, other = build_p1(), build_p1()
    sol = ocp.solve(MultipleShooting(N=25, integrator="euler"))
    fine = MultipleShooting(N=50, integrator="euler")
    assert ocp._other_mesh_duals(ocp.build(fine), sol)  # same statement: carried
    assert other._other_mesh_duals(other.build(fine), sol) == {}  # another OCP
    assert ocp._other_mesh_duals(ocp.build(DirectCollocation(N=10)), sol) == {}  # another method
    assert ocp._other_mesh_duals(ocp.build(MultipleShooting(N=50, integrator="rk4")), sol) == {}
    ocp.parameter("beta", 1.0)  # a changed statement
    assert ocp._other_mesh_duals(ocp.build(fine), sol) == {}
