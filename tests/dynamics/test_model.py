"""`Model`: AD Jacobians against finite differences and closed forms, discretization order,
parameters.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import DoubleIntegrator, Model, PlanarQuadrotor, Unicycle, rollout
from ocpkit.errors import DimensionError, OCPDefinitionError

MODELS = [Unicycle, DoubleIntegrator, PlanarQuadrotor]


def central_differences(model, x, u, eps=1e-6):
    A = np.empty((model.nx, model.nx))
    B = np.empty((model.nx, model.nu))
    for i in range(model.nx):
        e = np.zeros(model.nx)
        e[i] = eps
        A[:, i] = (model.ode(x + e, u) - model.ode(x - e, u)) / (2 * eps)
    for j in range(model.nu):
        e = np.zeros(model.nu)
        e[j] = eps
        B[:, j] = (model.ode(x, u + e) - model.ode(x, u - e)) / (2 * eps)
    return A, B


@pytest.mark.parametrize("model_cls", MODELS)
def test_linearize_matches_central_differences(model_cls):
    model = model_cls()
    rng = np.random.default_rng(42)
    for _ in range(5):
        x = rng.normal(size=model.nx)
        u = rng.normal(size=model.nu) * (10 if model.nx == 6 else 1)
        A, B = model.linearize(x, u)
        A_fd, B_fd = central_differences(model, x, u)
        assert A.shape == (model.nx, model.nx) and B.shape == (model.nx, model.nu)
        np.testing.assert_allclose(A, A_fd, atol=1e-7)
        np.testing.assert_allclose(B, B_fd, atol=1e-7)


def test_quadrotor_jacobian_closed_form():
    q = PlanarQuadrotor()
    p = q.params
    m, arm, Iyy, cdv, cdp = p["m"], p["l"], p["Iyy"], p["Cd_v"], p["Cd_phi"]
    x = np.array([1.0, 0.3, 5.0, -0.2, 0.4, 0.1])
    T1, T2 = 11.0, 13.5
    A, B = q.linearize(x, [T1, T2])
    T, phi = T1 + T2, x[4]
    A_ref = np.zeros((6, 6))
    A_ref[0, 1] = 1.0
    A_ref[1, 1] = -cdv / m
    A_ref[1, 4] = -T * np.cos(phi) / m
    A_ref[2, 3] = 1.0
    A_ref[3, 3] = -cdv / m
    A_ref[3, 4] = -T * np.sin(phi) / m
    A_ref[4, 5] = 1.0
    A_ref[5, 5] = -cdp / Iyy
    B_ref = np.zeros((6, 2))
    B_ref[1] = -np.sin(phi) / m
    B_ref[3] = np.cos(phi) / m
    B_ref[5] = [-arm / Iyy, arm / Iyy]
    np.testing.assert_allclose(A, A_ref, atol=1e-14)
    np.testing.assert_allclose(B, B_ref, atol=1e-14)


def test_quadrotor_hover_is_an_equilibrium():
    q = PlanarQuadrotor()
    xdot = q.ode([3.0, 0, 5.0, 0, 0, 0], [q.hover_thrust] * 2)
    np.testing.assert_allclose(xdot, np.zeros(6), atol=1e-14)
    assert q.hover_thrust == pytest.approx(0.5 * 2.5 * 9.807)
    assert q.control_bounds["T1"] == pytest.approx((0.0, 0.75 * 2.5 * 9.807))


def test_disturbance_enters_the_velocity_equations():
    q = PlanarQuadrotor()
    x, u = np.zeros(6), [q.hover_thrust] * 2
    diff = q.ode(x, u, d=[0.2, -0.3]) - q.ode(x, u)
    np.testing.assert_allclose(diff, [0, 0.2, 0, -0.3, 0, 0], atol=1e-15)


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_discretize_matches_the_formula(method):
    model = Unicycle()
    x, u, h = np.array([0.5, -1.0, 0.3]), np.array([0.8, 0.4]), 0.1
    f = model.ode
    if method == "euler":
        ref = x + h * f(x, u)
    else:
        k1 = f(x, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        ref = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    out = np.asarray(model.discretize(h, method)(x, u)).ravel()
    np.testing.assert_allclose(out, ref, atol=1e-15)
    two = np.asarray(model.discretize(2 * h, method, substeps=2)(x, u)).ravel()
    once = np.asarray(model.discretize(h, method)(out, u)).ravel()
    np.testing.assert_allclose(two, once, atol=1e-15)


def test_unicycle_constant_controls_follow_the_exact_circle():
    v, om, T = 1.0, 0.5, 2.0
    ro = rollout(Unicycle(), [0, 0, 0], np.tile([v, om], (40, 1)), T / 40, method="rk4")
    exact = [v / om * np.sin(om * T), v / om * (1 - np.cos(om * T)), om * T]
    np.testing.assert_allclose(ro.final[0], exact, atol=1e-7)


@pytest.mark.parametrize("method, order", [("euler", 1), ("rk4", 4)])
def test_global_error_shrinks_with_the_method_order(method, order):
    q = PlanarQuadrotor()
    x0 = [0.0, 1.0, 5.0, 0.5, 0.2, 0.3]
    thrust = [q.hover_thrust * 0.95, q.hover_thrust * 1.07]
    T = 2.0

    def final(n, substeps=1, how=method):
        return rollout(q, x0, np.tile(thrust, (n, 1)), T / n, method=how,
                       substeps=substeps).final[0]

    ref = final(20, substeps=400, how="rk4")
    errors = [np.linalg.norm(final(n) - ref) for n in (20, 40, 80)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    for r in ratios:
        assert r == pytest.approx(2.0**order, rel=0.15)


def test_with_params_changes_values_not_the_original():
    q = PlanarQuadrotor()
    heavy = q.with_params(m=5.0)
    assert heavy.params["m"] == 5.0 and q.params["m"] == 2.5
    x, u = np.zeros(6), [q.hover_thrust] * 2
    assert q.ode(x, u)[3] == pytest.approx(0.0, abs=1e-14)
    assert heavy.ode(x, u)[3] == pytest.approx(2 * q.hover_thrust / 5.0 - 9.807)
    with pytest.raises(OCPDefinitionError, match="unknown parameter 'mass'"):
        q.with_params(mass=3.0)
    # A mapping `p` overrides some parameters for one call.
    assert q.ode(x, u, p={"g": 0.0})[3] == pytest.approx(2 * q.hover_thrust / 2.5)


def test_user_model_by_name():
    cart = Model(["pos", "vel"], ["force"], params={"mass": 2.0},
                 ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"] / p["mass"]))
    A, B = cart.linearize([0.0, 0.0], [0.0])
    np.testing.assert_allclose(A, [[0, 1], [0, 0]])
    np.testing.assert_allclose(B, [[0], [0.5]])
    assert cart.state_names == ("pos", "vel") and cart.nu == 1


@pytest.mark.parametrize(
    "kwargs, exception, match",
    [
        ({"states": "xy"}, OCPDefinitionError, "`states` must be a list of names"),
        ({"states": ["p", "p"]}, OCPDefinitionError, "duplicate"),
        ({"ode": 3}, OCPDefinitionError, "`ode` must be callable"),
        ({"ode": lambda x, u, p: ca.vertcat(x["v"])}, DimensionError, "2 derivatives"),
        ({"ode": lambda x, u, p: ca.vertcat(x["vel"], u["f"])}, OCPDefinitionError,
         "unknown state 'vel'"),
        ({"control_bounds": {"f": (1, 0)}}, OCPDefinitionError, "lower 1.0 > upper 0.0"),
        ({"control_bounds": {"force": (0, 1)}}, OCPDefinitionError, "unknown control"),
    ],
)
def test_bad_model_definitions(kwargs, exception, match):
    args = dict(states=["p", "v"], controls=["f"], ode=lambda x, u, p: ca.vertcat(x["v"], u["f"]))
    args.update(kwargs)
    with pytest.raises(exception, match=match):
        Model(**args)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda m: m.linearize([0, 0], [0, 0]), r"`x` must have shape \(3,\)"),
        (lambda m: m.ode([0, 0, 0], [0]), r"`u` must have shape \(2,\)"),
        (lambda m: m.discretize(0.0), "`dt`"),
        (lambda m: m.step_function("midpoint"), "`method` must be one of"),
    ],
)
def test_bad_model_calls(call, match):
    with pytest.raises(ValueError, match=match):
        call(Unicycle())


def test_quadrotor_with_params_scales_thrust_bounds():
    from ocpkit.dynamics import PlanarQuadrotor

    heavy = PlanarQuadrotor().with_params(m=5.0)
    assert heavy.control_bounds["T1"] == pytest.approx((0.0, 0.75 * 5.0 * 9.807))
    assert heavy.hover_thrust == pytest.approx(0.5 * 5.0 * 9.807)
    assert PlanarQuadrotor().control_bounds["T2"][1] == pytest.approx(0.75 * 2.5 * 9.807)
