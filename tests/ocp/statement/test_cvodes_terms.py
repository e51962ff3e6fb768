"""The new terms through CVODES multiple shooting (an MX NLP): the same meaning as with the
fixed-step integrators (issue 12).
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, FreeTime, MultipleShooting

N = 10


def _integrator():
    return Model(["y"], ["u"], lambda x, u, p: [u["u"]], name="integrator")


def test_integral_of_time_and_tracking_with_cvodes():
    ocp = OCP(_integrator(), horizon=FreeTime(guess=1.0, lower=0.1, upper=10.0))
    ocp.initial_state([0.0])
    E = ocp.integral(lambda x, u: ocp.t)
    ocp.minimize(running=lambda x, u: (x["y"] - ca.sin(ocp.t)) ** 2 + u["u"] ** 2)
    ocp.subject_to_final(lambda xf, tf: E == 2.0)
    sol = ocp.solve(MultipleShooting(N=N, integrator="cvodes"), solver_options={"tol": 1e-10})
    assert sol.success, sol.message
    assert sol.tf == pytest.approx(2.0, rel=1e-7)  # int t dt = tf^2 / 2 = 2
    # the same piecewise-constant plan by RK4 with fine substeps
    ref = ocp.solve(MultipleShooting(N=N, integrator="rk4", substeps=40),
                    solver_options={"tol": 1e-10})
    assert sol.cost == pytest.approx(ref.cost, rel=1e-7)
    np.testing.assert_allclose(sol.u, ref.u, atol=1e-5)


def test_free_spring_constant_with_cvodes():
    spring = Model(["pos", "vel"], ["F"], lambda x, u, p: [x["vel"], -p["k"] * x["pos"] + u["F"]],
                   params={"k": 1.0}, name="spring")
    ocp = OCP(spring, horizon=2.0)
    ocp.initial_state([1.0, 0.0])
    ocp.final_state([-1.0, 0.0])
    ocp.variable("k", guess=2.0, lower=0.1, upper=5.0)
    ocp.minimize(running=lambda x, u: u["F"] ** 2)
    sol = ocp.solve(MultipleShooting(N=N, integrator="cvodes"), solver_options={"tol": 1e-10})
    assert sol.success, sol.message
    assert sol.variables["k"][0] == pytest.approx((np.pi / 2) ** 2, rel=1e-6)
