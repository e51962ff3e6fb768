"""DAEs: algebraic states at the collocation points, implicit steps in multiple shooting
(issue 12, item 6).

- ``x' = z, 0 = z - u`` equals the ODE ``x' = u`` (the same NLP optimum, to 1e-8);
- the nonlinear index-1 DAE ``x' = z - x + u, 0 = exp(z) - 1 - x^2`` equals the reduced ODE
  ``x' = log(1 + x^2) - x + u`` on the same discretization, by collocation and multiple
  shooting (Euler and RK4, on IPOPT and fatrop).
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import DimensionError, OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, SingleShooting

from .conftest import TIGHT

N = 12
DAE_COMBOS = [
    (lambda: MultipleShooting(N=N, integrator="euler"), "ipopt"),
    (lambda: MultipleShooting(N=N, integrator="rk4"), "ipopt"),
    (lambda: MultipleShooting(N=N, integrator="rk4", substeps=2), "ipopt"),
    (lambda: DirectCollocation(N=N), "ipopt"),
    (lambda: DirectCollocation(N=N, scheme="legendre"), "ipopt"),
    (lambda: MultipleShooting(N=N, integrator="euler"), "fatrop"),
    (lambda: DirectCollocation(N=N), "fatrop"),
    (lambda: MultipleShooting(N=N, integrator="rk4"), "sqpmethod"),
]
IDS = ["ms-euler", "ms-rk4", "ms-rk4-2", "dc", "dc-legendre", "ms-fatrop", "dc-fatrop", "ms-sqp"]


def _solve(model, make, solver):
    ocp = OCP(model, horizon=2.0)
    ocp.initial_state([1.0])
    ocp.final_state([0.2])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    sol = ocp.solve(make(), solver, TIGHT[solver])
    assert sol.success, sol.message
    return sol


def _ode(rhs):
    return Model(["x"], ["u"], lambda x, u, p: [rhs(x["x"], u["u"])], name="ode")


@pytest.mark.parametrize("make, solver", DAE_COMBOS, ids=IDS)
def test_trivial_dae_equals_the_ode(make, solver):
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"]], algebraics=["z"],
                alg=lambda x, u, p: x["z"] - u["u"], name="dae")
    sol = _solve(dae, make, solver)
    ref = _solve(_ode(lambda x, u: u), make, solver)
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.cost == pytest.approx(ref.cost, rel=tol)
    np.testing.assert_allclose(sol.x, ref.x, atol=10 * tol)
    z = sol.algebraic("z")
    assert z.shape == (N + 1,)
    np.testing.assert_allclose(z, np.ravel(sol.u_at(sol.t)), atol=1e-9)  # nu = 1


@pytest.mark.parametrize("make, solver", DAE_COMBOS, ids=IDS)
def test_index1_dae_equals_the_reduced_ode(make, solver):
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"] - x["x"] + u["u"]], algebraics=["z"],
                alg=lambda x, u, p: ca.exp(x["z"]) - 1 - x["x"] ** 2, name="dae")
    sol = _solve(dae, make, solver)
    ref = _solve(_ode(lambda x, u: ca.log(1 + x ** 2) - x + u), make, solver)
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.cost == pytest.approx(ref.cost, rel=tol)
    np.testing.assert_allclose(sol.x, ref.x, atol=10 * tol)
    np.testing.assert_allclose(sol.algebraic("z"), np.log(1 + sol.x[:, 0] ** 2), atol=1e-9)


def _dae():
    return Model(["x"], ["u"], lambda x, u, p: [x["z"]], algebraics=["z"],
                 alg=lambda x, u, p: x["z"] - u["u"], name="dae")


@pytest.mark.parametrize("make, match", [
    (lambda: SingleShooting(N=4), "SingleShooting cannot hold a DAE"),
])
def test_impossible_combinations_say_which_would_do(make, match):
    ocp = OCP(_dae(), horizon=1.0)
    ocp.initial_state([0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    with pytest.raises(OCPDefinitionError, match=match + ".*(MultipleShooting|DirectCollocation)"):
        ocp.solve(make())


def test_bad_dae_models_name_the_argument():
    with pytest.raises(DimensionError, match="`alg` must return 1 residuals"):
        Model(["x"], ["u"], lambda x, u, p: [x["z"]], algebraics=["z"],
              alg=lambda x, u, p: [x["z"], u["u"]])
    with pytest.raises(OCPDefinitionError, match="`alg` must be a function"):
        Model(["x"], ["u"], lambda x, u, p: [u["u"]], algebraics=["z"])
    with pytest.raises(OCPDefinitionError, match="`alg` needs `algebraics`"):
        Model(["x"], ["u"], lambda x, u, p: [u["u"]], alg=lambda x, u, p: [u["u"]])
    with pytest.raises(OCPDefinitionError, match="also states"):
        Model(["x"], ["u"], lambda x, u, p: [u["u"]], algebraics=["x"], alg=lambda x, u, p: [0])


def test_singular_algebraic_jacobian_at_the_guess_ends_with_a_named_result():
    # 0 = z^2 - (1 + x^2): dg/dz = 2 z vanishes at the guess z = 0. The solve must end
    # (success, or a failure naming its status), not hang.
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"] - 2 + u["u"]], algebraics=["z"],
                alg=lambda x, u, p: x["z"] ** 2 - 1 - x["x"] ** 2, name="dae")
    ocp = OCP(dae, horizon=1.0)
    ocp.initial_state([0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    sol = ocp.solve(MultipleShooting(N=8, integrator="euler"), solver_options={"max_iter": 200})
    if sol.success:  # the root found may be either sign
        assert np.all(np.isfinite(sol.x)) and np.isfinite(sol.cost)
    else:
        assert sol.status and "did not converge" in sol.message


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_algebraic_state_as_a_control_means_the_dae_in_collocation(scheme):
    # z written as a control with the algebraic equation as an equality path constraint:
    # with path constraints at the collocation points this is the DAE's collocation.
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"] - x["x"] + u["u"]], algebraics=["z"],
                alg=lambda x, u, p: ca.exp(x["z"]) - 1 - x["x"] ** 2, name="dae")
    as_control = Model(["x"], ["u", "z"], lambda x, u, p: [u["z"] - x["x"] + u["u"]], name="ctl")
    ref = _solve(dae, lambda: DirectCollocation(N=N, scheme=scheme), "ipopt")
    ocp = OCP(as_control, horizon=2.0)
    ocp.initial_state([1.0])
    ocp.final_state([0.2])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    ocp.subject_to_path(lambda x, u: ca.exp(u["z"]) - 1 - x["x"] ** 2 == 0)
    sol = ocp.solve(DirectCollocation(N=N, scheme=scheme), "ipopt", TIGHT["ipopt"])
    assert sol.success
    assert sol.cost == pytest.approx(ref.cost, rel=1e-8)
    np.testing.assert_allclose(sol.x, ref.x, atol=1e-8)
    # at the nodes only (the old default) the equation holds for the average control only
    nodes = ocp.solve(DirectCollocation(N=N, scheme=scheme, path_at="nodes"), "ipopt")
    assert abs(nodes.cost - ref.cost) > 1e-6 * abs(ref.cost) or not nodes.success


def test_a_dae_with_an_mx_only_operation_is_refused_clearly():
    def ode(x, u, p):
        M = ca.vertcat(ca.horzcat(2.0, 0.0), ca.horzcat(0.0, 1.0))
        return ca.solve(M, ca.vertcat(x["z"], u["u"]), "lapacklu")

    with pytest.raises(OCPDefinitionError, match="must have an SX form"):
        Model(["x", "y"], ["u"], ode, algebraics=["z"], alg=lambda x, u, p: x["z"] - u["u"])


@pytest.mark.parametrize("make", [lambda: MultipleShooting(N=N, integrator="rk4"),
                                  lambda: DirectCollocation(N=N)], ids=["ms-rk4", "dc"])
def test_algebraic_follows_the_plans_own_root(make):
    # 0 = z^2 - (1 + x^2) has two roots; the plan is pushed onto the negative one (z <= 0),
    # and sol.algebraic must report that root, not the one Newton finds from 0 or above.
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"] + u["u"]], algebraics=["z"],
                alg=lambda x, u, p: x["z"] ** 2 - 1 - x["x"] ** 2, name="two_roots")
    ocp = OCP(dae, horizon=1.0)
    ocp.initial_state([0.0])
    ocp.minimize(running=lambda x, u: (u["u"] - 1.5) ** 2 + x["x"] ** 2)
    sol = ocp.solve(make(), guess={"u": [1.5]})
    assert sol.success
    z = sol.algebraic("z")
    np.testing.assert_allclose(np.abs(z), np.sqrt(1 + sol.x[:, 0] ** 2), atol=1e-9)
    # the sign agrees with the plan's own variables at the first node
    nlp = ocp.build(make())
    start, n, _ = nlp.maps.z_blocks[0]
    assert np.sign(z[0]) == np.sign(sol._w[start])


@pytest.mark.parametrize("method", ["cvodes", "rk4"])
def test_a_dae_plan_resimulates_through_its_reduced_ode(method):
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"] - x["x"] + u["u"]], algebraics=["z"],
                alg=lambda x, u, p: ca.exp(x["z"]) - 1 - x["x"] ** 2, name="dae")
    sol = _solve(dae, lambda: DirectCollocation(N=20), "ipopt")
    # collocation of degree 3 is accurate to ~1e-9 here; a wrong z would show at 1e-2
    assert sol.resimulate(method).node_error < 1e-7


def test_index1_dae_by_idas_equals_the_reduced_ode_by_cvodes():
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"] - x["x"] + u["u"]], algebraics=["z"],
                alg=lambda x, u, p: ca.exp(x["z"]) - 1 - x["x"] ** 2, name="dae")
    make = lambda: MultipleShooting(N=8, integrator="cvodes")  # noqa: E731
    sol = _solve(dae, make, "ipopt")
    ref = _solve(_ode(lambda x, u: ca.log(1 + x ** 2) - x + u), make, "ipopt")
    assert sol.cost == pytest.approx(ref.cost, rel=1e-7)  # both adaptive, tolerances 1e-10
    np.testing.assert_allclose(sol.x, ref.x, atol=1e-7)


def test_algebraic_states_start_consistent_with_the_guess():
    dae = Model(["x"], ["u"], lambda x, u, p: [x["z"] - x["x"] + u["u"]], algebraics=["z"],
                alg=lambda x, u, p: ca.exp(x["z"]) - 1 - x["x"] ** 2, name="dae")
    ocp = OCP(dae, horizon=2.0)
    ocp.initial_state([1.0])
    ocp.final_state([0.2])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    for tr in (MultipleShooting(N=4, integrator="rk4"), DirectCollocation(N=4)):
        nlp = ocp.build(tr)
        w0, _ = ocp._start(nlp, None)
        g = ocp.default_guess()
        for start, n, tau in nlp.maps.z_blocks:
            x = g.X(np.array([tau]))[0, 0]
            np.testing.assert_allclose(w0[start:start + n], np.log(1 + x ** 2), atol=1e-10)
