"""LQR: gains against python-control on hand-derived Jacobians and theory, the control law,
saturation, and bad input.
"""

import numpy as np
import pytest

from ocpkit.controllers import LQR
from ocpkit.dynamics import DoubleIntegrator, PlanarQuadrotor
from ocpkit.errors import DimensionError, SolveError

Q_P3 = 100 * np.diag([1, 0.1, 1, 0.1, 0.1, 0.1])
R_P3 = np.eye(2)
HOVER = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])


def quad_jacobians(quad, thrust_total):
    """The quadrotor's Jacobians at a level state with total thrust `thrust_total`, by hand."""
    p = quad.params
    m, cd, cphi, arm, iyy = p["m"], p["Cd_v"], p["Cd_phi"], p["l"], p["Iyy"]
    A = np.zeros((6, 6))
    A[0, 1] = A[2, 3] = A[4, 5] = 1.0
    A[1, 1] = A[3, 3] = -cd / m
    A[1, 4] = -thrust_total / m
    A[5, 5] = -cphi / iyy
    B = np.zeros((6, 2))
    B[3, :] = 1.0 / m
    B[5, :] = [-arm / iyy, arm / iyy]
    return A, B


@pytest.mark.parametrize("thrust_total", [None, 25.92018])
def test_quadrotor_gain_matches_python_control_on_hand_jacobians(thrust_total):
    import control

    quad = PlanarQuadrotor()
    total = 2 * quad.hover_thrust if thrust_total is None else thrust_total
    lqr = LQR(quad, HOVER, [total / 2, total / 2], Q_P3, R_P3)
    A, B = quad_jacobians(quad, total)
    np.testing.assert_allclose(lqr.A, A, atol=1e-12)
    np.testing.assert_allclose(lqr.B, B, atol=1e-12)
    K, S, _ = control.lqr(A, B, Q_P3, R_P3)
    np.testing.assert_allclose(lqr.K, K, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lqr.S, S, rtol=1e-9, atol=1e-9)
    # Theory: a position weight q on a channel driven by two inputs of weight 1 each gives
    # the position gain sqrt(q / 2) per input, whatever the drag and the thrust.
    np.testing.assert_allclose(lqr.K[:, 2], [np.sqrt(50), np.sqrt(50)], rtol=1e-9)
    np.testing.assert_allclose(lqr.K[:, 0], [np.sqrt(50), -np.sqrt(50)], rtol=1e-9)
    assert np.all(lqr.E.real < 0)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(A - B @ lqr.K)), np.sort_complex(lqr.E), atol=1e-8
    )


def test_spec_K0_at_the_plans_first_control():
    # K_0 of the spec is linearized at the plan's first node: the start hover state with the
    # plan's first control, total thrust 25.92018 N (not the hover thrust 24.5175 N).
    quad = PlanarQuadrotor()
    lqr = LQR(quad, HOVER, [12.960090, 12.960090], Q_P3, R_P3)
    K0 = [[7.0711, 6.0807, 7.0711, 4.6387, -25.0938, -5.4745],
          [-7.0711, -6.0807, 7.0711, 4.6387, 25.0938, 5.4745]]
    np.testing.assert_allclose(lqr.K, K0, atol=1e-3)


def test_control_law_vectorized_and_saturated():
    quad = PlanarQuadrotor()
    uh = quad.hover_thrust
    lqr = LQR(quad, HOVER, [uh, uh], Q_P3, R_P3)
    np.testing.assert_allclose(lqr(0.0, HOVER), [uh, uh])
    rng = np.random.default_rng(3)
    X = HOVER + 0.05 * rng.standard_normal((7, 6))
    U = lqr(1.0, X)
    assert U.shape == (7, 2)
    for r in range(7):
        np.testing.assert_allclose(U[r], lqr(1.0, X[r]), rtol=1e-14)
        np.testing.assert_allclose(U[r], [uh, uh] - lqr.K @ (X[r] - HOVER), rtol=1e-12)
    far = HOVER + np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])   # 10 m too low: full thrust
    t_max = 0.75 * quad.params["m"] * quad.params["g"]
    np.testing.assert_allclose(lqr(0.0, far), [t_max, t_max])
    free = LQR(quad, HOVER, [uh, uh], Q_P3, R_P3, saturate=False)
    np.testing.assert_allclose(free(0.0, far), uh + np.sqrt(50) * 10.0, rtol=1e-9)


def test_cost_to_go_is_quadratic_form():
    di = DoubleIntegrator()
    lqr = LQR(di, np.zeros(4), np.zeros(2), np.eye(4), np.eye(2))
    x0 = np.array([1.0, -2.0, 0.5, 0.0])
    assert lqr.cost_to_go(x0) == pytest.approx(x0 @ lqr.S @ x0, rel=1e-14)
    # The double integrator decouples: per axis, S = [[sqrt(3), 1], [1, sqrt(3)]].
    s = np.sqrt(3.0)
    np.testing.assert_allclose(lqr.S[np.ix_([0, 2], [0, 2])], [[s, 1], [1, s]], rtol=1e-9)
    np.testing.assert_allclose(lqr.K[0, [0, 2]], [1.0, s], rtol=1e-9)


def test_unstabilizable_point_raises_solve_error():
    quad = PlanarQuadrotor()   # zero thrust: x and vx cannot be influenced
    with pytest.raises(SolveError, match="no stabilizing solution"):
        LQR(quad, [10, 0, 7, 0, 0, 0], [0.0, 0.0], Q_P3, R_P3)


DI = DoubleIntegrator()
I4, I2 = np.eye(4), np.eye(2)


@pytest.mark.parametrize(
    "kwargs, exception, match",
    [
        ({"Q": np.eye(3)}, DimensionError, r"`Q` must have shape \(4, 4\), got shape \(3, 3\)"),
        ({"R": np.eye(3)}, DimensionError, r"`R` must have shape \(2, 2\)"),
        ({"R": [1.0, 1.0]}, DimensionError, r"`R` must have shape \(2, 2\), got shape \(2,\)"),
        ({"Q": np.triu(np.ones((4, 4)))}, ValueError, r"`Q` must be symmetric"),
        ({"R": [[1.0, 0.5], [0.0, 1.0]]}, ValueError, r"`R` must be symmetric"),
        ({"Q": -I4}, ValueError, r"`Q` must be positive semidefinite"),
        ({"R": np.diag([1.0, 0.0])}, ValueError, r"`R` must be positive definite"),
        ({"R": np.diag([1.0, -1.0])}, ValueError, r"`R` must be positive definite"),
        ({"Q": np.full((4, 4), np.nan)}, DimensionError, r"`Q` must be finite"),
        ({"x_ref": np.zeros(3)}, DimensionError, r"`x_ref` must have shape \(4,\)"),
        ({"u_ref": np.zeros(4)}, DimensionError, r"`u_ref` must have shape \(2,\)"),
        ({"model": "double_integrator"}, TypeError, r"`model` must be an ocpkit Model"),
    ],
)
def test_bad_input(kwargs, exception, match):
    args = {"model": DI, "x_ref": np.zeros(4), "u_ref": np.zeros(2), "Q": I4, "R": I2}
    args.update(kwargs)
    with pytest.raises(exception, match=match):
        LQR(args.pop("model"), args.pop("x_ref"), args.pop("u_ref"), args.pop("Q"), args.pop("R"))


def test_bad_state_shape_in_call():
    lqr = LQR(DI, np.zeros(4), np.zeros(2), I4, I2)
    with pytest.raises(DimensionError, match=r"`x` must have shape \(4,\) or \(R, 4\)"):
        lqr(0.0, np.zeros(5))
