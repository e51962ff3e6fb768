"""Design variables and model parameters replaced by name (issue 12, item 3).

A spring from ``pos = 1`` to ``pos = -1`` at rest in 2 s: with the spring constant free
(``ocp.variable("k")`` names the model's parameter) the spring does the work, at
``k = (pi / 2)^2`` in continuous time. Against plain `casadi.Opti` scripts of the same
discretization (to 1e-8), on every transcription and solver.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting

from . import _opti
from .conftest import TIGHT, combos

N = 16
TF = 2.0


def _spring():
    return Model(["pos", "vel"], ["F"],
                 lambda x, u, p: [x["vel"], -p["k"] * x["pos"] + u["F"]],
                 params={"k": 1.0}, name="spring")


def _ocp(weight=0.1):
    ocp = OCP(_spring(), horizon=TF)
    ocp.initial_state([1.0, 0.0])
    ocp.final_state([-1.0, 0.0])
    k = ocp.variable("k", guess=1.0, lower=0.1, upper=5.0)
    ocp.minimize(running=lambda x, u: u["F"] ** 2, terminal=lambda xf, tf: weight * (k - 2.0) ** 2)
    return ocp


@combos()
def test_free_spring_constant_equals_opti(make, method, solver):
    sol = _ocp().solve(make(N), solver, TIGHT[solver])
    assert sol.success, sol.message
    ref = _opti.solve(lambda x, u, v: ca.vertcat(x[1], -v[0] * x[0] + u),
                      lambda x, u, t, v: u ** 2, 2, 1, N, method, TF, x0=[1.0, 0.0],
                      xf={0: -1.0, 1: 0.0}, terminal=lambda xf, tf, E, v: 0.1 * (v[0] - 2.0) ** 2,
                      variables=[(1, 1.0, 0.1, 5.0)])
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.variables["k"].shape == (1,)
    assert sol.variables["k"][0] == pytest.approx(ref["V"][0][0], rel=tol)
    assert sol.cost == pytest.approx(ref["cost"], rel=tol, abs=tol)
    np.testing.assert_allclose(sol.x.T, ref["X"], atol=10 * tol)


def test_free_spring_constant_reaches_the_continuous_optimum():
    # Without the terminal term the spring alone moves the mass: u = 0, k = (pi / tf)^2.
    sol = _ocp(weight=0.0).solve(DirectCollocation(N=20), "ipopt", TIGHT["ipopt"])
    assert sol.success
    assert sol.variables["k"][0] == pytest.approx((np.pi / TF) ** 2, rel=1e-6)
    assert abs(sol.cost) < 1e-8


def test_resimulation_uses_the_optimized_parameter():
    sol = _ocp(weight=0.0).solve(DirectCollocation(N=20))
    assert sol.resimulate("cvodes").final_error < 1e-5


def test_model_parameter_set_twice_without_rebuild():
    ocp = OCP(_spring(), horizon=TF)
    ocp.initial_state([1.0, 0.0])
    ocp.final_state([-1.0, 0.0])
    ocp.parameter("k", 2.0)
    ocp.minimize(running=lambda x, u: u["F"] ** 2)
    tr = MultipleShooting(N=N, integrator="rk4")
    first = ocp.solve(tr, "ipopt", TIGHT["ipopt"])
    builds = ocp.n_builds
    for value in (3.0, 0.5):
        ocp.set_parameter("k", value)
        sol = ocp.solve(tr, "ipopt", TIGHT["ipopt"])
        assert ocp.n_builds == builds and sol.stats.build_time == 0
        # the same as an OCP on the model with that value, built afresh
        other = OCP(_spring().with_params(k=value), horizon=TF)
        other.initial_state([1.0, 0.0])
        other.final_state([-1.0, 0.0])
        other.minimize(running=lambda x, u: u["F"] ** 2)
        ref = other.solve(tr, "ipopt", TIGHT["ipopt"])
        assert sol.cost == pytest.approx(ref.cost, rel=1e-9)
        np.testing.assert_allclose(sol.u, ref.u, atol=1e-8)
        assert sol.cost != pytest.approx(first.cost, rel=1e-3)
        assert sol.resimulate("rk4").node_error < 1e-3  # resimulated with the new value


def test_variable_in_path_constraint_and_running_cost():
    # A design variable as a level: hold pos below a, pay for a; a = the smallest level
    # that lets the mass reach pos = 1 (a plain variable, no model parameter).
    model = Model(["pos"], ["u"], lambda x, u, p: [u["u"]], name="integrator")
    ocp = OCP(model, horizon=1.0)
    ocp.initial_state([0.0])
    ocp.final_state([1.0])
    a = ocp.variable("a", guess=3.0, lower=0.0, upper=10.0)
    ocp.minimize(running=lambda x, u: 1e-3 * u["u"] ** 2 + a)
    ocp.subject_to_path(lambda x, u: x["pos"] <= a)
    for tr, solver in ((MultipleShooting(N=10, integrator="euler"), "ipopt"),
                       (MultipleShooting(N=10, integrator="euler"), "fatrop"),
                       (DirectCollocation(N=10), "ipopt")):
        sol = ocp.solve(tr, solver)
        assert sol.success, sol.message
        assert sol.variables["a"][0] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("decl, match", [
    (lambda o: o.variable("pos"), "clashes with the model's state 'pos'"),
    (lambda o: o.variable("F"), "clashes with the model's control 'F'"),
    (lambda o: o.parameter("vel", 1.0), "clashes with the model's state 'vel'"),
    (lambda o: o.variable("a", lower=2.0, upper=1.0), r"`lower` 2.0 > `upper` 1.0"),
    (lambda o: o.variable("a", lower=float("nan")), "must not be NaN"),
    (lambda o: o.variable("a", guess=float("nan")), "must not be NaN"),
    (lambda o: o.variable("a", guess=[1.0, 2.0], lower=[0.0, 0.0, 0.0]), "different sizes"),
    (lambda o: (o.parameter("a", 1.0), o.variable("a")), "already declared"),
    (lambda o: (o.variable("a"), o.parameter("a", 1.0)), "already declared"),
    (lambda o: o.variable("k", guess=[1.0, 2.0]), "one entry"),
    (lambda o: o.variable("2x"), "identifier"),
])
def test_bad_declarations_name_the_argument(decl, match):
    ocp = OCP(_spring(), horizon=TF)
    with pytest.raises(OCPDefinitionError, match=match):
        decl(ocp)


def test_vector_variable():
    model = Model(["pos"], ["u"], lambda x, u, p: [u["u"]], name="integrator")
    ocp = OCP(model, horizon=1.0)
    ocp.initial_state([0.0])
    c = ocp.variable("c", guess=[0.0, 0.0], lower=-5.0, upper=5.0)
    # the best constant pair: c0 the final state, c1 the control
    ocp.minimize(running=lambda x, u: (u["u"] - c[1]) ** 2 + (c[1] - 2.0) ** 2,
                 terminal=lambda xf, tf: (xf["pos"] - c[0]) ** 2 + (c[0] - 1.5) ** 2)
    sol = ocp.solve(MultipleShooting(N=5, integrator="euler"))
    assert sol.variables["c"].shape == (2,)
    # stationarity in c: c1 = (u + 2) / 2, c0 = (xf + 1.5) / 2; in u: u = c1 + (c0 - xf);
    # solved: u = 1.75, xf = 1.75, c = (1.625, 1.875)
    np.testing.assert_allclose(sol.variables["c"], [1.625, 1.875], atol=1e-7)
    np.testing.assert_allclose(sol.u[:, 0], 1.75, atol=1e-7)


def test_variable_guesses_from_a_dict_and_from_a_solution():
    ocp = _ocp(weight=0.0)
    tr = MultipleShooting(N=N, integrator="rk4")
    nlp = ocp.build(tr)
    w0, _ = ocp._start(nlp, {"variables": {"k": 2.5}})
    assert w0[nlp.maps.v_idx[0]][0] == 2.5
    sol = ocp.solve(tr, guess={"variables": {"k": 2.5}})
    assert sol.success
    again = ocp.solve(MultipleShooting(N=2 * N, integrator="rk4"), guess=sol)
    assert again.success and again.stats.iterations <= sol.stats.iterations
    w0, _ = ocp._start(ocp.build(MultipleShooting(N=2 * N, integrator="rk4")), sol)
    assert w0[ocp.build(MultipleShooting(N=2 * N, integrator="rk4")).maps.v_idx[0]][0] == \
        pytest.approx(sol.variables["k"][0])
    with pytest.raises(OCPDefinitionError, match="no design variables"):
        ocp.solve(tr, guess={"variables": {"kk": 1.0}})
    with pytest.raises(OCPDefinitionError, match="must not be NaN"):
        ocp.solve(tr, guess={"variables": {"k": float("nan")}})
