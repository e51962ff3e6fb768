"""CVODES intervals integrate the running cost under error control (found with issue 14)."""

import numpy as np
import pytest

from ocpkit.ocp import MultipleShooting

from .test_sampling import lq_ocp


def test_cvodes_interval_cost_matches_the_exact_rk4_cost():
    # x' = u with piecewise-constant u: RK4 integrates x and the cost x^2 + u^2 exactly, so
    # both transcriptions have the same NLP optimum.
    ocp = lq_ocp()
    rk4 = ocp.solve(MultipleShooting(N=20, integrator="rk4"), solver_options={"tol": 1e-12})
    cv = ocp.solve(MultipleShooting(N=20, integrator="cvodes"), solver_options={"tol": 1e-12})
    assert rk4.success and cv.success
    # before the fix: 0.75379 against 0.76172
    assert cv.cost == pytest.approx(rk4.cost, rel=1e-7)
    np.testing.assert_allclose(cv.u, rk4.u, atol=1e-5)
