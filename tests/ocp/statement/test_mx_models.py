"""MX models: an ode with no SX form is detected and assembled without expansion (issue 12,
item 7).

A 2-link arm whose accelerations come from ``ca.solve(M(q), tau - C(q, dq), "lapacklu")``
(a linear solver plugin: MX only) against the same arm with ``M^{-1}`` written out (SX):
the same model values and Jacobians, and the same optimum on every transcription.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, SingleShooting

from .conftest import TIGHT

N = 15
A_, B_, C_ = 3.0, 1.0, 1.0


def _arm(explicit: bool) -> Model:
    def ode(x, u, p):
        q2, dq1, dq2 = x["q2"], x["dq1"], x["dq2"]
        m11, m12, m22 = A_ + 2 * B_ * ca.cos(q2), C_ + B_ * ca.cos(q2), C_
        c = ca.vertcat(-B_ * ca.sin(q2) * (2 * dq1 * dq2 + dq2 ** 2), B_ * ca.sin(q2) * dq1 ** 2)
        rhs = ca.vertcat(u["t1"], u["t2"]) - c
        if explicit:
            det = m11 * m22 - m12 * m12
            dd = ca.vertcat(m22 * rhs[0] - m12 * rhs[1], -m12 * rhs[0] + m11 * rhs[1]) / det
        else:
            M = ca.vertcat(ca.horzcat(m11, m12), ca.horzcat(m12, m22))
            dd = ca.solve(M, rhs, "lapacklu")
        return ca.vertcat(dq1, dq2, dd)

    return Model(["q1", "q2", "dq1", "dq2"], ["t1", "t2"], ode,
                 name="arm_sx" if explicit else "arm_mx")


def test_mx_model_is_detected_and_equals_its_sx_twin():
    sx, mx = _arm(True), _arm(False)
    assert not sx.is_mx and mx.is_mx
    rng = np.random.default_rng(12)
    for _ in range(5):
        x, u = rng.normal(size=4), rng.normal(size=2)
        np.testing.assert_allclose(mx.ode(x, u), sx.ode(x, u), atol=1e-12)
        for a, b in zip(mx.linearize(x, u), sx.linearize(x, u)):
            np.testing.assert_allclose(a, b, atol=1e-11)


def _solve(model, tr, solver):
    ocp = OCP(model, horizon=2.0)
    ocp.initial_state([0.0, 0.0, 0.0, 0.0])
    ocp.final_state([np.pi / 2, 0.0, 0.0, 0.0])
    ocp.minimize(running=lambda x, u: u["t1"] ** 2 + u["t2"] ** 2)
    return ocp.solve(tr, solver, TIGHT[solver])


@pytest.mark.parametrize("make, solver", [
    (lambda: MultipleShooting(N=N, integrator="rk4"), "ipopt"),
    (lambda: SingleShooting(N=N), "ipopt"),
    (lambda: DirectCollocation(N=N), "ipopt"),
    (lambda: MultipleShooting(N=N, integrator="euler"), "fatrop"),
], ids=["ms-rk4", "ss-rk4", "dc", "ms-fatrop"])
def test_mx_arm_equals_the_explicit_inverse(make, solver):
    ref = _solve(_arm(True), make(), solver)
    sol = _solve(_arm(False), make(), solver)
    assert ref.success and sol.success, sol.message
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.cost == pytest.approx(ref.cost, rel=tol)
    np.testing.assert_allclose(sol.x, ref.x, atol=10 * tol)
    np.testing.assert_allclose(sol.u, ref.u, atol=100 * tol)


def test_mx_model_plan_resimulates_as_its_twin():
    sol = _solve(_arm(False), MultipleShooting(N=N, integrator="rk4"), "ipopt")
    ref = _solve(_arm(True), MultipleShooting(N=N, integrator="rk4"), "ipopt")
    a, b = sol.resimulate("rk4"), ref.resimulate("rk4")
    np.testing.assert_allclose(a.x, b.x, atol=1e-7)
    assert 0 < a.node_error < 0.05  # RK4 with h = 0.13 s on the arm
