"""The start-point guard's shortcut: an NLP proven free of NaN and inf at finite points
(`ocpkit.ocp.solvers.hazard`) skips the evaluation at a finite, modest start, and only there.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocpkit.ocp import OCP, MultipleShooting
from ocpkit.ocp.session import guard
from ocpkit.ocp.solvers.watchdog import needs_watchdog
from tests._small_problems import rest_to_rest

pytestmark = pytest.mark.skipif(not needs_watchdog("fatrop"),
                                reason="the hazard pass runs only where fatrop is watched")


def _guard(ocp: OCP, solver: str = "fatrop"):
    nlp = ocp.build(MultipleShooting(N=10), solver)
    return nlp, guard._guard(nlp)


def test_a_polynomial_problem_is_proven_and_solves_as_before():
    ocp = rest_to_rest()
    nlp, g = _guard(ocp)
    assert g.proven
    sol = ocp.solve(MultipleShooting(N=10), solver="fatrop")
    ref = rest_to_rest().solve(MultipleShooting(N=10), solver="ipopt")
    assert sol.success and ref.success
    # minimum energy double integrator, rest to rest over 1 in 2 s: 12 d^2 / T^3 = 1.5,
    # reached by the discretization only approximately; both solvers agree
    assert abs(sol.cost - ref.cost) <= 1e-6 * abs(ref.cost)
    assert 1.4 < ref.cost < 1.6


@pytest.mark.parametrize("cost", [lambda x, u: ca.exp(u["force"]),  # overflows: inf
                                  lambda x, u: ca.sqrt(2 + u["force"]),  # NaN below -2
                                  lambda x, u: 1 / (1 + x["pos"] ** 2)])  # a pole
def test_a_cost_that_can_be_nonfinite_is_not_proven(cost):
    _, g = _guard(rest_to_rest(cost))
    assert not g.proven


def test_only_the_watched_solvers_take_the_shortcut():
    _, g = _guard(rest_to_rest(), "ipopt")  # no hazard pass for IPOPT: its first solve pays none
    assert not g.proven


@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e9])
def test_a_start_that_is_not_modest_is_still_evaluated(bad):
    nlp, g = _guard(rest_to_rest())
    assert g.proven
    calls = []
    finite = g.grad.finite
    g.grad.finite = lambda w, p: calls.append(1) or finite(w, p)  # type: ignore[method-assign]
    try:
        lbx, ubx = np.full(nlp.maps.nw, -np.inf), np.full(nlp.maps.nw, np.inf)
        w0 = np.zeros(nlp.maps.nw)
        assert guard.check_start(nlp, w0, np.zeros(0), (lbx, ubx)) is None
        assert calls == []  # skipped: proven and modest
        w0[3] = bad
        out = guard.check_start(nlp, w0, np.zeros(0), (lbx, ubx))
        assert calls == [1]  # evaluated
        if np.isfinite(bad):
            assert out is None  # 1e9 is finite everywhere here
        else:
            assert out is not None and out[1]["return_status"] == "Invalid_Number_Detected"
    finally:
        del g.grad.finite


def test_a_proven_nlp_makes_no_guard_function_until_a_start_needs_one():
    nlp, g = _guard(rest_to_rest())
    lbx, ubx = np.full(nlp.maps.nw, -np.inf), np.full(nlp.maps.nw, np.inf)
    assert guard.check_start(nlp, np.zeros(nlp.maps.nw), np.zeros(0), (lbx, ubx)) is None
    assert not g._made  # skipped, nothing made
    w0 = np.zeros(nlp.maps.nw)
    w0[0] = np.nan
    out = guard.check_start(nlp, w0, np.zeros(0), (lbx, ubx))
    assert g._made and out is not None
    assert out[1]["return_status"] == "Invalid_Number_Detected"
