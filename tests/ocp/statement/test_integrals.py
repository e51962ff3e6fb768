"""`ocp.integral`: integrals by the transcription's own quadrature (issue 12, item 5).

- ``integral(t)`` is ``tf^2 / 2`` for RK4 and collocation (exact for a linear integrand) and
  the left Riemann sum ``tf^2 (N - 1) / (2 N)`` for forward Euler, for a fixed and a free
  final time (a final constraint on the integral then sets tf);
- the isoperimetric problem: the curve ``y(s)`` over [0, 1], ``y(0) = y(1) = 0``, of length
  L enclosing the most area is a circular arc; its area is known in closed form. Against
  plain `casadi.Opti` scripts of the same discretization (to 1e-8) and the closed form.
"""

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting

from . import _opti
from .conftest import TIGHT, combos

N = 20
LENGTH = 1.2


def _integrator():
    return Model(["y"], ["u"], lambda x, u, p: [u["u"]], name="integrator")


def _expected(method, tf):
    return tf ** 2 / 2 * ((N - 1) / N if method == "euler" else 1.0)


@combos()
def test_integral_of_time_fixed_horizon(make, method, solver):
    ocp = OCP(_integrator(), horizon=3.0)
    ocp.initial_state([0.0])
    E = ocp.integral(lambda x, u: ocp.t)
    ocp.minimize(running=lambda x, u: u["u"] ** 2, terminal=lambda xf, tf: E)
    sol = ocp.solve(make(N), solver, TIGHT[solver])
    assert sol.success, sol.message
    assert sol.cost == pytest.approx(_expected(method, 3.0), rel=1e-9)


@combos()
def test_integral_of_time_sets_a_free_final_time(make, method, solver, request):
    if request.node.callspec.id == "ms-euler-fatrop":
        # fatrop reaches tf = 2.05196 (the Euler sum's) but never meets its termination
        # test; the same happens on this problem stated without integrals (a clock state
        # e' = 1 with e(tf) = 2): fatrop's, not the integral's. DC on fatrop converges.
        pytest.xfail("fatrop does not terminate on this degenerate free-time problem")
    ocp = OCP(_integrator(), horizon=FreeTime(guess=1.0, lower=0.1, upper=10.0))
    ocp.initial_state([0.0])
    E = ocp.integral(lambda x, u: ocp.t)
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    ocp.subject_to_final(lambda xf, tf: E == 2.0)
    sol = ocp.solve(make(N), solver, TIGHT[solver])
    assert sol.success, sol.message
    assert _expected(method, sol.tf) == pytest.approx(2.0, rel=1e-8)


def _arc_area(length: float) -> float:
    theta = brentq(lambda th: np.sin(th) / th - 1.0 / length, 1e-6, np.pi - 1e-9)
    R = 0.5 / np.sin(theta)
    return R ** 2 * (theta - np.sin(theta) * np.cos(theta))


#: A half sine and its slope (fatrop diverges from the half sine with zero slopes).
GUESS = {"x": lambda t: [0.3 * np.sin(np.pi * t)], "u": lambda t: [0.3 * np.pi * np.cos(np.pi * t)]}


def _isoperimetric():
    ocp = OCP(_integrator(), horizon=1.0)
    ocp.initial_state([0.0])
    ocp.final_state([0.0])
    L = ocp.integral(lambda x, u: ca.sqrt(1 + u["u"] ** 2))
    ocp.subject_to_final(lambda xf, tf: L == LENGTH)
    ocp.minimize(running=lambda x, u: -x["y"])
    return ocp


@combos()
def test_isoperimetric_equals_opti(make, method, solver):
    opts = dict(TIGHT[solver])
    if solver == "sqpmethod":  # the exact Hessian of -area is indefinite: SQP diverges
        opts["hessian_approximation"] = "limited-memory"  # (88 iterations)
    sol = _isoperimetric().solve(make(N), solver, opts, guess=GUESS)
    assert sol.success, sol.message
    ref = _opti.solve(lambda x, u, v: u, lambda x, u, t, v: -x, 1, 1, N, method, 1.0, x0=[0.0],
                      xf={0: 0.0}, integrand=lambda x, u, t, v: ca.sqrt(1 + u ** 2),
                      final=lambda xf, tf, x0, E, v: [E == LENGTH],
                      x_guess=0.3 * np.sin(np.pi * np.linspace(0, 1, N + 1))[None, :])
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.cost == pytest.approx(ref["cost"], rel=tol)
    np.testing.assert_allclose(sol.x[:, 0], ref["X"][0], atol=10 * tol)


@pytest.mark.parametrize("make, tol", [
    (lambda: DirectCollocation(N=40), 1e-6),
    (lambda: MultipleShooting(N=200, integrator="rk4"), 1e-4),
], ids=["dc", "ms-rk4"])
def test_isoperimetric_reaches_the_circular_arc(make, tol):
    sol = _isoperimetric().solve(make(), guess=GUESS)
    assert sol.success, sol.message
    assert -sol.cost == pytest.approx(_arc_area(LENGTH), rel=tol)
    # the arc's height at the middle: R (1 - cos theta)
    theta = brentq(lambda th: np.sin(th) / th - 1.0 / LENGTH, 1e-6, np.pi - 1e-9)
    R = 0.5 / np.sin(theta)
    assert sol.x_at(0.5)[0] == pytest.approx(R * (1 - np.cos(theta)), rel=10 * tol)


def test_integral_of_a_vector_names_the_argument():
    ocp = OCP(_integrator(), horizon=1.0)
    with pytest.raises(OCPDefinitionError, match="`integrand` must return a scalar"):
        ocp.integral(lambda x, u: ca.vertcat(x["y"], u["u"]))
    with pytest.raises(OCPDefinitionError, match="`integrand` must be a function"):
        ocp.integral(1.0)


def test_integral_in_a_running_cost_is_refused():
    ocp = OCP(_integrator(), horizon=1.0)
    E = ocp.integral(lambda x, u: u["u"] ** 2)
    with pytest.raises(OCPDefinitionError, match="integrals have a value at the end only"):
        ocp.minimize(running=lambda x, u: E * x["y"])  # refused where it is stated
    with pytest.raises(OCPDefinitionError, match="integrals have a value at the end only"):
        ocp.integral(lambda x, u: E)
