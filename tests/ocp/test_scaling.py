"""fatrop's objective is scaled as IPOPT's gradient-based rule does, and the scale is reported."""

import numpy as np
import pytest

from ocpkit.bench.mpc_reference import P3_START, p3_mpc_ocp
from ocpkit.ocp import MultipleShooting
from ocpkit.ocp.solvers.scaling import MAX_GRADIENT

TR = MultipleShooting(N=20, integrator="rk4")


def _ocp(weight=1.0):
    ocp = p3_mpc_ocp()
    ocp.initial_state(P3_START)
    if weight != 1.0:
        running = ocp._running
        ocp._running = running * weight  # the same problem, the cost times `weight`
        ocp._version += 1
    return ocp


def test_fatrop_converges_on_a_badly_scaled_cost_as_on_a_well_scaled_one():
    sol = _ocp().solve(TR, solver="fatrop")
    well = _ocp(1e-3).solve(TR, solver="fatrop")
    assert sol.success and well.success
    assert sol.stats.iterations <= 2 * well.stats.iterations + 10
    assert well.stats.objective_scale == 1.0  # gradients below 100: left alone
    # Reported unscaled: IPOPT started at fatrop's optimum stays there, with the same cost
    # (the two costs may sit in different local optima, over and under the obstacle).
    check = _ocp().solve(TR, "ipopt", guess=sol)
    assert check.cost == pytest.approx(sol.cost, rel=1e-7) and check.cost > 1e3
    # The scale is IPOPT's rule at the start point.
    ocp = _ocp()
    nlp = ocp.build(TR, "fatrop")
    w0, _ = ocp._start(nlp, None)
    grad = np.asarray(nlp.scaling.grad(w0, ocp._p_value())).ravel()
    assert sol.stats.objective_scale == pytest.approx(MAX_GRADIENT / np.abs(grad).max(), rel=1e-12)
    assert 1e-3 < sol.stats.objective_scale < 0.9  # 0.5 here: the start gradient is 200


def test_unscaled_fatrop_does_not_converge_on_that_cost():
    """The reason for the scaling: the same NLP with the scale pinned to 1."""
    ocp = _ocp()
    nlp = ocp.build(TR, "fatrop", {"fatrop.max_iter": 300})
    lbx, ubx, lbg, ubg = ocp._numbers(nlp)
    w0, _ = ocp._start(nlp, None)
    nlp.solver(x0=w0, p=np.append(ocp._p_value(), 1.0), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = nlp.solver.stats()
    assert not stats["success"] and stats["iter_count"] >= 300
    scaled = ocp.solve(TR, "fatrop", {"fatrop.max_iter": 300})
    assert scaled.success and scaled.stats.iterations < 100


def test_ipopt_and_sqpmethod_are_not_rescaled():
    for solver in ("ipopt", "sqpmethod"):
        nlp = _ocp(1e-3).build(TR, solver)
        assert nlp.scaling is None
    sol = _ocp().solve(TR, "ipopt")
    assert sol.stats.objective_scale == 1.0


def test_multipliers_come_back_unscaled():
    ocp = _ocp()
    a = ocp.solve(TR, "fatrop")
    b = ocp.solve(TR, "ipopt", guess=a)  # the same local optimum, started there
    assert b.success and b.cost == pytest.approx(a.cost, rel=1e-7)
    scale = np.abs(b._lam_g).max()
    np.testing.assert_allclose(a._lam_g, b._lam_g, atol=1e-5 * scale)


def test_exported_fatrop_function_scales_as_solve_does():
    ocp = _ocp()
    sol = ocp.solve(TR, solver="fatrop")
    assert sol.stats.objective_scale < 1
    out = ocp.to_function(TR, solver="fatrop")(x0=P3_START, p=[0.0, 0.0])  # wx, wy
    np.testing.assert_allclose(np.array(out["X"]).T, sol.x, atol=1e-8, rtol=0)
    np.testing.assert_allclose(np.array(out["U"]).T, sol.u, atol=1e-8, rtol=0)
