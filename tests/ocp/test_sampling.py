"""`Solution.x_at` / `u_at`: the time-major shape rule, the horizon check, and sampling on
the transcription's own polynomial (collocation) or integrator (shooting).
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import DimensionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, SingleShooting, Solution
from ocpkit.ocp.transcriptions.collocation import collocation_coefficients


def lq_ocp():
    """min int_0^1 x^2 + u^2, x' = u, x(0) = 1, x(1) free: x*(t) = cosh(1 - t) / cosh(1)."""
    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: u["u"], name="lq")
    ocp = OCP(model, horizon=1.0)
    ocp.initial_state([1.0])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    return ocp


def pendulum_ocp():
    """A nonlinear two-state problem: swing a damped pendulum to rest in 2 s."""
    model = Model(states=["th", "om"], controls=["tau"],
                  ode=lambda x, u, p: ca.vertcat(
                      x["om"], -ca.sin(x["th"]) - 0.1 * x["om"] + u["tau"]),
                  name="pendulum")
    ocp = OCP(model, horizon=2.0)
    ocp.initial_state([1.0, 0.0])
    ocp.final_state([0.0, 0.0])
    ocp.minimize(running=lambda x, u: u["tau"] ** 2)
    return ocp


TIGHT = {"tol": 1e-12}


@pytest.fixture(scope="module")
def dc_sol():
    return pendulum_ocp().solve(DirectCollocation(N=10, degree=3), solver_options=TIGHT)


@pytest.mark.parametrize("transcription", [
    DirectCollocation(N=10, degree=3), DirectCollocation(N=10, degree=2, controls="constant"),
    MultipleShooting(N=10, integrator="rk4"), MultipleShooting(N=10, integrator="euler"),
    SingleShooting(N=10),
], ids=repr)
def test_shape_rule_is_time_major(transcription):
    sol = pendulum_ocp().solve(transcription)
    assert sol.success
    assert sol.x_at(0.3).shape == (2,)
    assert sol.u_at(0.3).shape == (1,)
    ts = np.linspace(0.0, sol.tf, 7)
    assert sol.x_at(ts).shape == (7, 2)
    assert sol.u_at(ts).shape == (7, 1)
    assert sol.x_at([0.1]).shape == (1, 2)
    # Every node sampled gives the node's state (from the interval starting there).
    np.testing.assert_allclose(sol.x_at(sol.t), sol.x, atol=1e-8)
    np.testing.assert_array_equal(sol.x_at(sol.t[:-1]), sol.x[:-1])
    # A scalar and a one-element array agree.
    np.testing.assert_array_equal(sol.x_at(0.37), sol.x_at(np.array([0.37]))[0])


@pytest.mark.parametrize("t, match", [
    (-0.1, r"`t` must lie in the horizon \[0, 2\], got -0.1"),
    (2.5, r"`t` must lie in the horizon \[0, 2\], got 2.5"),
    ([0.0, 1.0, 3.0], r"horizon \[0, 2\], got 3 \(1 of 3 outside\)"),
    (float("nan"), r"`t` must not be NaN \(the horizon is \[0, 2\]\)"),
    ([0.5, np.nan], r"`t` must not be NaN"),
    (np.zeros((2, 2)), r"`t` must be a scalar or 1-dimensional, got shape \(2, 2\)"),
    ("soon", r"`t` must be a number"),
])
@pytest.mark.parametrize("which", ["x_at", "u_at"])
def test_times_outside_the_horizon_or_nan_raise(dc_sol, which, t, match):
    with pytest.raises(DimensionError, match=match):
        getattr(dc_sol, which)(t)


def test_round_off_at_the_horizon_end_is_accepted(dc_sol):
    np.testing.assert_allclose(dc_sol.x_at(dc_sol.tf * (1 + 1e-13)), dc_sol.x[-1], atol=1e-8)


def _collocation_states(sol, nlp):
    """The collocation states straight from the iterate's labelled variables, (N, d, nx)."""
    out = [[] for _ in range(sol.N)]
    for start, n, label, node, kind in nlp.maps.var_labels:
        if label == "collocation state":
            out[node].append(sol._w[start:start + n])
    return np.array(out)


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_x_at_follows_the_collocation_polynomial(scheme):
    ocp, tr = pendulum_ocp(), DirectCollocation(N=10, degree=3, scheme=scheme)
    sol = ocp.solve(tr, solver_options=TIGHT)
    assert sol.success
    root, C, D, B = collocation_coefficients(3, scheme)
    xc = _collocation_states(sol, ocp.build(tr, solver_options=TIGHT))  # (N, 3, 2)
    h = np.diff(sol.t)
    t_col = sol.t[:-1, None] + root[None, 1:] * h[:, None]  # (N, 3)
    # The polynomial passes through the collocation states ...
    got = sol.x_at(t_col.ravel()).reshape(sol.N, 3, 2)
    np.testing.assert_allclose(got, xc, rtol=0, atol=1e-12)
    # ... and its derivative there is the model's dynamics (the collocation equations),
    # at the collocated controls.
    f = sol.model.f
    eps = 1e-6
    for k in (0, 4, 9):
        for j in range(3):
            tj = t_col[k, j]
            lo, hi = max(tj - eps, sol.t[k]), min(tj + eps, sol.t[k + 1])
            lo = lo if lo > sol.t[k] else sol.t[k] + 1e-12  # stay in interval k
            fd = (sol.x_at(hi) - sol.x_at(lo)) / (hi - lo)
            uc = sol.u_points[1][k, j]  # the collocated control of interval k at root j
            fx = np.asarray(f(xc[k, j], uc, sol.model.param_values, 0)).ravel()
            np.testing.assert_allclose(fd, fx, atol=1e-6)
    # The polynomial's end value is the next node (continuity), for Legendre too.
    ends = sol.x_at(sol.t[1:] - 1e-14 * sol.tf)
    np.testing.assert_allclose(ends, sol.x[1:], atol=1e-9)


def test_x_at_matches_an_accurate_integration_to_the_discretization_error():
    ocp = lq_ocp()
    sol = ocp.solve(DirectCollocation(N=10, degree=3), solver_options=TIGHT)
    res = sol.resimulate(refine=20)  # CVODES, tolerance 1e-10, on the collocated controls
    between = np.abs(sol.x_at(res.t) - res.x).max()
    linear = np.abs(np.interp(res.t, sol.t, sol.x[:, 0]) - res.x[:, 0]).max()
    # measured: 3.6e-9 between the nodes, 3.2e-9 at the nodes; straight lines 1.2e-3
    assert between <= 3 * max(res.node_error, 1e-9)
    assert between < 1e-8 and linear > 1e-3
    exact = np.cosh(1 - res.t) / np.cosh(1.0)
    assert np.abs(sol.x_at(res.t)[:, 0] - exact).max() < 2e-7


def test_shooting_states_follow_the_integrator():
    sol = pendulum_ocp().solve(MultipleShooting(N=10, integrator="rk4"), solver_options=TIGHT)
    m = sol.model
    k, frac = 4, 0.3
    h = frac * (sol.t[k + 1] - sol.t[k])
    x, u = sol.x[k], sol.u[k]

    def f(z):
        return np.asarray(m.f(z, u, m.param_values, 0)).ravel()

    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    expected = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(sol.x_at(sol.t[k] + h), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sol.u_at(sol.t[k] + h), u)


def test_collocation_polynomial_survives_save_and_load(dc_sol, tmp_path):
    back = Solution.load(dc_sol.save(tmp_path / "dc"))
    ts = np.linspace(0.0, dc_sol.tf, 33)
    np.testing.assert_allclose(back.x_at(ts), dc_sol.x_at(ts), rtol=0, atol=1e-15)
    np.testing.assert_allclose(back.u_at(ts), dc_sol.u_at(ts), rtol=0, atol=1e-15)
