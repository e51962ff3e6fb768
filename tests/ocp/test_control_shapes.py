"""Control shapes of the shooting transcriptions: "constant", "linear", "cubic".

References: the minimum-energy double integrator (x from 0 to 1 at rest in 1 s; optimal
u = 6 - 12 t, cost 12, which RK4 integrates exactly once the control is linear), and an
independent `casadi.Opti` script of RK4 multiple shooting with the control written from
the textbook (hat functions; the uniform cubic B-spline basis).
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, SingleShooting

DI = Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]], name="di")
PEND = Model(states=["q", "w"], controls=["u"],
             ode=lambda x, u, p: [x["w"], -ca.sin(x["q"]) + u["u"]], name="pend")
TIGHT = {"ipopt": {"tol": 1e-12}, "sqpmethod": {"tol_pr": 1e-10, "tol_du": 1e-10}}


def min_energy() -> OCP:
    ocp = OCP(DI, 1.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    return ocp


# sqpmethod with "cubic": its default convexification ("regularize", a Gershgorin bound)
# crawls on the coupled coefficients (500 iterations at cost 12.0000); "eigen-clip"
# converges in 9
@pytest.mark.parametrize("cls", [MultipleShooting, SingleShooting])
@pytest.mark.parametrize("shape, solver", [("linear", "ipopt"), ("cubic", "ipopt"),
                                           ("linear", "sqpmethod"), ("cubic", "sqpmethod")])
def test_minimum_energy_cost_is_exactly_12(cls, shape, solver):
    opts = dict(TIGHT[solver])
    if solver == "sqpmethod" and shape == "cubic":
        opts["convexify_strategy"] = "eigen-clip"
    sol = min_energy().solve(cls(N=5, integrator="rk4", controls=shape), solver, opts)
    assert sol.success
    assert sol.cost == pytest.approx(12.0, abs=1e-9)
    t = np.linspace(0.0, 1.0, 23)
    np.testing.assert_allclose(sol.u_at(t)[:, 0], 6 - 12 * t, atol=1e-7)  # u_at follows
    np.testing.assert_allclose(sol.x_at(t)[:, 0], 3 * t ** 2 - 2 * t ** 3, atol=1e-9)


def test_piecewise_constant_is_above_12():
    sol = min_energy().solve(MultipleShooting(N=5, integrator="rk4"))
    assert sol.cost > 12.0 + 0.1


@pytest.mark.parametrize("shape", ["linear", "cubic"])
def test_cvodes_sees_the_shape(shape):
    sol = min_energy().solve(MultipleShooting(N=4, integrator="cvodes", controls=shape))
    assert sol.success
    assert sol.cost == pytest.approx(12.0, abs=1e-7)


def _bspline_basis(shape: str, s):
    if shape == "linear":
        return [1 - s, s]
    return [(1 - s) ** 3 / 6, (3 * s ** 3 - 6 * s ** 2 + 4) / 6,
            (-3 * s ** 3 + 3 * s ** 2 + 3 * s + 1) / 6, s ** 3 / 6]


def opti_shaped(shape: str, N: int, tf: float, u_max: float) -> dict:
    """RK4 multiple shooting of the pendulum with a shaped control, from the textbook."""
    opti = ca.Opti()
    deg = 1 if shape == "linear" else 3
    X, C = opti.variable(2, N + 1), opti.variable(1, N + deg)
    h = tf / N

    def rhs(z, s, c):
        u = sum(b * c[j] for j, b in enumerate(_bspline_basis(shape, s)))
        x = z[:2]
        return ca.vertcat(x[1], -ca.sin(x[0]) + u, x[0] ** 2 + x[1] ** 2 + u ** 2)

    J = 0
    for k in range(N):
        c = [C[k + j] for j in range(deg + 1)]
        z = ca.vertcat(X[:, k], 0)
        k1 = rhs(z, 0.0, c)
        k2 = rhs(z + h / 2 * k1, 0.5, c)
        k3 = rhs(z + h / 2 * k2, 0.5, c)
        k4 = rhs(z + h * k3, 1.0, c)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        opti.subject_to(X[:, k + 1] == z[:2])
        J = J + z[2]
    opti.subject_to(X[:, 0] == ca.vertcat(1.0, 0.0))
    opti.subject_to(opti.bounded(-u_max, ca.vec(C), u_max))
    opti.minimize(J + 10 * ca.sumsqr(X[:, N]))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-12, "sb": "yes"})
    sol = opti.solve()
    return {"cost": float(sol.value(J + 10 * ca.sumsqr(X[:, N]))), "X": sol.value(X),
            "C": np.atleast_1d(sol.value(C))}


def pendulum(u_max: float) -> OCP:
    ocp = OCP(PEND, 3.0)
    ocp.initial_state([1.0, 0.0])
    ocp.bound_control("u", -u_max, u_max)
    ocp.minimize(running=lambda x, u: x["q"] ** 2 + x["w"] ** 2 + u["u"] ** 2,
                 terminal=lambda xf, tf: 10 * (xf["q"] ** 2 + xf["w"] ** 2))
    return ocp


@pytest.mark.parametrize("cls", [MultipleShooting, SingleShooting])
@pytest.mark.parametrize("shape", ["linear", "cubic"])
def test_shaped_controls_match_an_opti_script_and_hold_their_bounds(cls, shape):
    N, u_max = 6, 0.3
    sol = pendulum(u_max).solve(cls(N=N, integrator="rk4", controls=shape), "ipopt",
                                TIGHT["ipopt"])
    ref = opti_shaped(shape, N, 3.0, u_max)
    assert sol.success
    assert sol.cost == pytest.approx(ref["cost"], abs=1e-8)
    np.testing.assert_allclose(sol.x.T, ref["X"], atol=1e-7)
    u = sol.u_at(np.linspace(0.0, 3.0, 301))[:, 0]
    assert np.abs(u).max() >= u_max - 1e-6  # the bound is active ...
    assert np.all(np.abs(u) <= u_max + 1e-7)  # ... and holds between the nodes (IPOPT's
    # bound relaxation is 1e-8 relative)


def test_path_constraints_at_the_nodes_see_the_node_values():
    ocp = min_energy()
    ocp.subject_to_path(lambda x, u: u["u"] <= 5.0)
    sol = ocp.solve(MultipleShooting(N=4, integrator="rk4", controls="linear"))
    assert sol.success
    assert sol.u_at(0.0)[0] == pytest.approx(5.0, abs=1e-6)  # 6 - 12 t would start at 6


def test_fatrop_refuses_a_shaped_control():
    with pytest.raises(OCPDefinitionError, match="controls='linear'.*stage-wise"):
        min_energy().solve(MultipleShooting(N=4, controls="linear"), "fatrop")


@pytest.mark.parametrize("kwargs, match", [
    ({"controls": "quadratic"}, "`controls` must be one of"),
    ({"controls": 3}, "`controls` must be one of"),
    ({"controls": "cubic", "N": 2}, "`controls='cubic'` needs N >= 3"),
], ids=["unknown", "not-a-string", "too-few-intervals"])
@pytest.mark.parametrize("cls", [MultipleShooting, SingleShooting])
def test_bad_control_shapes(cls, kwargs, match):
    kw = {"N": 4, **kwargs}
    with pytest.raises(OCPDefinitionError, match=match):
        cls(**kw)


def test_constant_shape_builds_the_same_nlp():
    ocp = min_energy()
    a = ocp.build(MultipleShooting(N=5))
    b = ocp.build(MultipleShooting(N=5, controls="constant"))
    assert a is b
    lin = ocp.build(MultipleShooting(N=5, controls="linear"))
    assert lin.maps.u_idx.shape == (6, 1) and a.maps.u_idx.shape == (5, 1)


@pytest.mark.parametrize("shape", ["linear", "cubic"])
@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_collocation_with_a_shaped_control(shape, scheme):
    sol = min_energy().solve(DirectCollocation(N=5, controls=shape, scheme=scheme))
    assert sol.success and sol.cost == pytest.approx(12.0, abs=1e-9)
    t = np.linspace(0.0, 1.0, 13)
    np.testing.assert_allclose(sol.u_at(t)[:, 0], 6 - 12 * t, atol=1e-9)
    # bounded everywhere, where collocated controls overshoot between their points
    u_max, fine = 0.3, np.linspace(0.0, 3.0, 301)
    shaped = pendulum(u_max).solve(DirectCollocation(N=6, controls=shape, scheme=scheme))
    collocated = pendulum(u_max).solve(DirectCollocation(N=6, scheme=scheme))
    assert np.abs(shaped.u_at(fine)).max() <= u_max + 1e-7
    assert np.abs(collocated.u_at(fine)).max() > u_max + 0.1


def test_collocation_refuses_a_bad_shape():
    with pytest.raises(OCPDefinitionError, match="`controls` must be one of"):
        DirectCollocation(N=4, controls="spline")
    with pytest.raises(OCPDefinitionError, match="`controls='cubic'` needs N >= 3"):
        DirectCollocation(N=2, controls="cubic")
    with pytest.raises(OCPDefinitionError, match="stage-wise"):
        min_energy().solve(DirectCollocation(N=4, controls="cubic"), "fatrop")


def test_mpc_applies_a_linear_shape_and_refuses_a_cubic_one():
    from ocpkit.controllers import MPC

    def ocp():
        o = OCP(DI, 2.0)
        o.final_state([1.0, 0.0])
        o.minimize(running=lambda x, u: u["u"] ** 2)
        return o

    mpc = MPC(ocp(), MultipleShooting(N=10, integrator="rk4", controls="linear"),
              sampling_time=0.2)
    u = mpc(0.0, np.array([0.1, 0.3]))
    ref = ocp()
    ref.initial_state([0.1, 0.3])
    plan = ref.solve(MultipleShooting(N=10, integrator="rk4", controls="linear"))
    assert u[0] == pytest.approx(plan.u_at(0.0)[0], abs=1e-7)
    with pytest.raises(OCPDefinitionError, match="`transcription` has controls='cubic'"):
        MPC(ocp(), MultipleShooting(N=10, controls="cubic"), sampling_time=0.2)
