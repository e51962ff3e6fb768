"""The numpy translation of SX functions used by `rollout` agrees with CasADi itself."""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model, rollout
from ocpkit.dynamics.vectorized import BatchFunction

a, b = ca.SX.sym("a"), ca.SX.sym("b")
EXPRESSIONS = {
    "arith": (a + b) * (a - b) / (1 + b**2) - 3 * a,
    "powers": a**2 + ca.sqrt(ca.fabs(b)) + ca.fabs(a) ** 1.5 + ca.power(ca.fabs(b) + 1, a),
    "trig": ca.sin(a) * ca.cos(b) + ca.tan(a / 4) + ca.atan2(a, b) + ca.atan(b),
    "inverse trig": ca.asin(a / 10) + ca.acos(b / 10) + ca.asinh(a) + ca.atanh(b / 10),
    "hyperbolic": ca.sinh(a / 3) + ca.cosh(b / 3) + ca.tanh(a) + ca.acosh(ca.fabs(b) + 1),
    "exp log": ca.exp(-(a**2)) + ca.log(1 + b**2) + ca.log1p(b**2) + ca.expm1(a / 5),
    "min max": ca.fmin(a, b) + ca.fmax(a, 2 * b) + ca.floor(a) + ca.ceil(b) + ca.sign(a),
    "fmod copysign hypot": ca.fmod(a, 1.5) + ca.copysign(a, b) + ca.hypot(a, b),
    "logic": ca.if_else(a > b, a, b**2) + (a <= 0.3) + ca.logic_and(a > 0, b < 0)
    + ca.logic_or(a == b, a != 0.0) + ca.logic_not(b > 0),
    "constant output": ca.SX(2.5) + 0 * a,
}


@pytest.mark.parametrize("name", list(EXPRESSIONS))
def test_numpy_translation_matches_casadi(name):
    expr = EXPRESSIONS[name]
    fun = ca.Function("f", [a, b], [ca.vertcat(expr, 2 * a)])
    batch = BatchFunction(fun, [True, True])
    assert batch.backend == "numpy"
    rng = np.random.default_rng(1)
    A = rng.uniform(-3, 3, size=(1, 400))
    B = rng.uniform(-3, 3, size=(1, 400))
    out = batch(A, B)[0]
    ref = np.asarray(fun.map(400)(A, B))
    assert out.shape == (2, 400)
    np.testing.assert_allclose(out, ref, rtol=1e-13, atol=1e-13)


def test_structural_zero_output_rows_are_zero():
    x = ca.SX.sym("x", 2)
    fun = ca.Function("f", [x], [ca.vertcat(x[0] * x[1], ca.SX(1, 1))])  # second nz empty
    out = BatchFunction(fun, [True])(np.ones((2, 3)) * 2)[0]
    np.testing.assert_array_equal(out, [[4, 4, 4], [0, 0, 0]])


def test_shared_inputs_broadcast():
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    fun = ca.Function("f", [x, p], [x * p[0] + p[1]])
    out = BatchFunction(fun, [True, False])(np.arange(6.0).reshape(2, 3), np.array([2.0, 1.0]))
    np.testing.assert_array_equal(out[0], 2 * np.arange(6.0).reshape(2, 3) + 1)


def test_untranslatable_function_falls_back_to_casadi_map():
    model = Model(["z"], ["w"], lambda x, u, p: ca.vertcat(ca.erf(x["z"]) + u["w"]), name="erfy")
    batch = BatchFunction(model.step_function("rk4"), [True, True, False, False, True])
    assert batch.backend == "casadi"
    ro = rollout(model, [[0.1], [0.5], [-1.0]], np.full((20, 1), 0.2), 0.05, n_rollouts=3,
                 method="rk4")
    F = model.discretize(0.05, "rk4")
    for r, z0 in enumerate([0.1, 0.5, -1.0]):
        z = np.array([z0])
        for _ in range(20):
            z = np.asarray(F(z, [0.2])).ravel()
        np.testing.assert_allclose(ro.final[r], z, atol=1e-14)
