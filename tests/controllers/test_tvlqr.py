"""TVLQR against the finite-horizon Riccati solution of an LTI problem; discrete LQR vs dlqr."""

from types import SimpleNamespace

import control
import numpy as np
import pytest
from scipy.linalg import expm

from ocpkit.controllers import LQR, TVLQR, simulate
from ocpkit.controllers.lqr import zoh_discretize
from ocpkit.dynamics import DoubleIntegrator, Model

Q = np.diag([2.0, 1.0, 0.5, 0.3])
R = np.diag([0.5, 2.0])
QF = np.diag([10.0, 3.0, 1.0, 4.0])


def _lti():
    di = DoubleIntegrator(a_max=1e3)
    A, B = di.linearize(np.zeros(4), np.zeros(2))
    return di, A, B


def _rest_plan(T, N, nx=4, nu=2):
    return SimpleNamespace(t=np.linspace(0, T, N + 1), x=np.zeros((N + 1, nx)), u=np.zeros((N, nu)))


def _riccati_by_hamiltonian(A, B, t, T):
    """S(t) of -S' = A'S + SA - SBR^-1B'S + Q, S(T) = QF, from the Hamiltonian's exponential."""
    n = A.shape[0]
    H = np.block([[A, -B @ np.linalg.solve(R, B.T)], [-Q, -A.T]])
    M = expm(H * (t - T)) @ np.vstack([np.eye(n), QF])
    return M[n:] @ np.linalg.inv(M[:n])


def test_tvlqr_on_an_lti_problem_is_the_finite_horizon_lqr():
    di, A, B = _lti()
    T = 3.0
    tv = TVLQR(di, _rest_plan(T, 6), Q, R, Qf=QF, grid=5)
    for i in (0, 7, 18, tv.t_grid.size - 1):
        S_ref = _riccati_by_hamiltonian(A, B, tv.t_grid[i], T)
        np.testing.assert_allclose(tv.S[i], S_ref, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(
            tv.gains[i], np.linalg.solve(R, B.T @ S_ref), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(tv.S[-1], QF)
    x = np.array([1.0, -2.0, 0.5, 0.1])
    np.testing.assert_allclose(tv(0.0, x), -tv.gains[0] @ x, atol=1e-12)


def test_tvlqr_far_from_the_end_is_the_infinite_horizon_lqr():
    di, A, B = _lti()
    tv = TVLQR(di, _rest_plan(40.0, 4), Q, R, Qf=QF, grid=2)
    lqr = LQR(di, np.zeros(4), np.zeros(2), Q, R)
    np.testing.assert_allclose(tv.S[0], lqr.S, rtol=1e-6)
    np.testing.assert_allclose(tv.gains[0], lqr.K, rtol=1e-6)


def test_tvlqr_tracks_a_plan_of_a_nonlinear_model():
    from ocpkit.dynamics import Unicycle
    from ocpkit.ocp import OCP, MultipleShooting

    ocp = OCP(Unicycle(), horizon=5.0)
    ocp.initial_state([0.0, 0.0, 0.0])
    ocp.final_state([2.0, 1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["v"] ** 2 + u["om"] ** 2)
    plan = ocp.solve(MultipleShooting(N=25, integrator="rk4")).raise_for_status()
    tv = TVLQR(ocp.model, plan, np.eye(3) * 10, np.eye(2))
    sim = simulate(ocp.model, tv, [0.1, -0.1, 0.1], dt=0.02, steps=250, method="rk4")
    free = simulate(ocp.model, plan.u, [0.1, -0.1, 0.1], dt=0.2, steps=25, method="rk4")
    err_tv = np.linalg.norm(sim.final - plan.x[-1])
    err_ol = np.linalg.norm(free.final - plan.x[-1])
    assert err_tv < 0.05 < err_ol


def test_discrete_lqr_is_control_dlqr_on_the_exact_discretization():
    di = DoubleIntegrator(a_max=1e3)
    dt = 0.2
    d = LQR(di, np.zeros(4), np.zeros(2), Q, R, discrete=True, dt=dt)
    # The double integrator's exact discretization, written out.
    Ad = np.eye(4)
    Ad[0, 2] = Ad[1, 3] = dt
    Bd = np.zeros((4, 2))
    Bd[0, 0] = Bd[1, 1] = dt ** 2 / 2
    Bd[2, 0] = Bd[3, 1] = dt
    np.testing.assert_allclose(d.Ad, Ad, atol=1e-14)
    np.testing.assert_allclose(d.Bd, Bd, atol=1e-14)
    K, S, E = control.dlqr(Ad, Bd, Q, R)
    np.testing.assert_allclose(d.K, K, rtol=1e-10)
    np.testing.assert_allclose(d.S, S, rtol=1e-10)
    assert np.abs(d.E).max() < 1
    # The discrete Riccati equation holds.
    res = Ad.T @ S @ Ad - S - Ad.T @ S @ Bd @ np.linalg.solve(R + Bd.T @ S @ Bd, Bd.T @ S @ Ad) + Q
    assert np.abs(res).max() < 1e-9
    # A sampled loop with the held control: the state goes as (Ad - Bd K)^k exactly.
    x0 = np.array([1.0, -1.0, 0.5, 0.0])
    sim = simulate(di, d, x0, dt=dt, steps=10, method="rk4", clip=False)  # RK4 exact on this
    np.testing.assert_allclose(sim.final, np.linalg.matrix_power(Ad - Bd @ K, 10) @ x0, atol=1e-10)


def test_zoh_discretize_matches_a_fine_integration():
    m = Model(states=["a", "b"], controls=["u"],
              ode=lambda x, u, p: [-0.5 * x["a"] + x["b"], -2.0 * x["a"] - 0.1 * x["b"] + u["u"]])
    A, B = m.linearize([0.0, 0.0], [0.0])
    Ad, Bd = zoh_discretize(A, B, 0.3)
    sim = simulate(m, np.array([[0.7]]), [1.0, -1.0], dt=0.3, steps=1, method="rk4", substeps=200)
    np.testing.assert_allclose(sim.final, Ad @ [1.0, -1.0] + Bd @ [0.7], atol=1e-10)


@pytest.mark.parametrize("kwargs, match", [
    ({"discrete": True}, "dt"),
    ({"dt": 0.1}, "discrete"),
    ({"discrete": True, "dt": -1.0}, "dt"),
])
def test_discrete_lqr_arguments(kwargs, match):
    di = DoubleIntegrator()
    with pytest.raises(ValueError, match=match):
        LQR(di, np.zeros(4), np.zeros(2), Q, R, **kwargs)


def test_gain_scheduled_lqr_flags_near_singular_gains():
    from ocpkit.controllers import GainScheduledLQR

    # p' = p + s u: an unstable mode with authority s, K = (1 + sqrt(1 + s^2)) / s, so
    # 1 + sqrt(2) at s = 1 and about 400 at s = 0.005 (near-uncontrollable).
    m = Model(states=["p", "s"], controls=["u"],
              ode=lambda x, u, p: [x["p"] + x["s"] * u["u"], -x["s"]])
    N = 6
    x = np.column_stack([np.linspace(0, 1, N + 1), np.ones(N + 1)])
    x[3, 1] = 0.005
    plan = SimpleNamespace(t=np.linspace(0, 1, N + 1), x=x, u=np.zeros((N, 1)))
    with pytest.warns(RuntimeWarning, match=r"near-singular gains.*node 3 \(t = 0.5\)"):
        gs = GainScheduledLQR(m, plan, np.diag([1.0, 0.0]), np.eye(1))
    assert gs.gain_norms[3] == pytest.approx((1 + np.sqrt(1 + 0.005 ** 2)) / 0.005, rel=1e-6)
    assert np.median(gs.gain_norms) == pytest.approx(1 + np.sqrt(2), rel=1e-6)


@pytest.mark.parametrize("t, match", [(float("nan"), "`t` must be finite"),
                                      ("soon", "`t` must be a number")])
def test_tvlqr_refuses_a_time_that_is_no_finite_number(t, match):
    model = _lti()[0]
    tv = TVLQR(model, _rest_plan(2.0, 10), np.eye(4), np.eye(2))
    with pytest.raises(ValueError, match=match):
        tv(t, np.zeros(4))
