"""simulate: LQR cost recovery on a linear model, the homework's after-step wind against a
hand-written loop, open-loop arrays, noise seeds, clipping and bad input.
"""

import numpy as np
import pytest

from ocpkit.controllers import LQR, simulate
from ocpkit.dynamics import DoubleIntegrator, PlanarQuadrotor, WindField, rollout
from ocpkit.errors import DimensionError

HOVER = np.array([1.0, 0.0, 5.0, 0.0, 0.0, 0.0])


def stage_cost(sim, Q, R):
    """Trapezoid rule for the state term, the step's control for the control term."""
    xq = np.einsum("ki,ij,kj->k", sim.x, Q, sim.x)
    uq = np.einsum("ki,ij,kj->k", sim.u, R, sim.u)
    dt = sim.t[1] - sim.t[0]
    return float(np.trapezoid(xq, dx=dt) + uq.sum() * dt)


@pytest.mark.parametrize("method, dt", [("rk4", 0.005), ("euler", 0.001)])
def test_closed_loop_recovers_lqr_cost(method, dt):
    di = DoubleIntegrator()
    Q, R = np.diag([2.0, 1.0, 0.5, 0.5]), np.diag([1.0, 3.0])
    lqr = LQR(di, np.zeros(4), np.zeros(2), Q, R, saturate=False)
    x0 = np.array([1.0, -0.5, 0.2, 0.3])
    sim = simulate(di, lqr, x0, dt, int(round(30.0 / dt)), method=method, clip=False)
    assert sim.x.shape == (sim.t.size, 4) and sim.u.shape == (sim.t.size - 1, 2)
    assert np.abs(sim.final).max() < 1e-3
    assert stage_cost(sim, Q, R) == pytest.approx(x0 @ lqr.S @ x0, rel=0.02)


def test_after_step_wind_matches_the_homework_loop():
    quad = PlanarQuadrotor()
    uh = quad.hover_thrust
    wind = WindField.homework()
    lqr = LQR(quad, HOVER, [uh, uh], 10 * np.eye(6), np.eye(2))
    dt, steps = 0.05, 40
    sim = simulate(quad, lqr, HOVER, dt, steps, disturbance=wind, disturbance_mode="after_step")
    # The homework: an Euler step, then v += dt * wind at the new position; clipped thrusts.
    lo, hi = quad.control_bounds_arrays()
    x = HOVER.copy()
    for k in range(steps):
        u = np.clip(lqr(k * dt, x), lo, hi)
        np.testing.assert_allclose(sim.u[k], u, rtol=1e-12, atol=1e-12)
        x = x + dt * quad.ode(x, u)
        w = wind(x[0], x[2])
        x[1] += dt * w[0]
        x[3] += dt * w[1]
        np.testing.assert_allclose(sim.x[k + 1], x, rtol=1e-12, atol=1e-12)
    assert np.linalg.norm(sim.final - HOVER) > 0.05      # the wind did push it
    # In "dynamics" mode the wind enters the model's (wx, wy) at the start of the step.
    dyn = simulate(quad, lqr, HOVER, dt, 1, disturbance=wind)
    x1 = HOVER + dt * quad.ode(HOVER, [uh, uh], d=wind(HOVER[0], HOVER[2]))
    np.testing.assert_allclose(dyn.x[1], x1, rtol=1e-12)


def test_open_loop_array_and_scalar_controller():
    di = DoubleIntegrator()
    s = np.linspace(0, 2 * np.pi, 100)
    u = np.column_stack([np.sin(s), np.cos(s)])
    sim = simulate(di, u, np.zeros(4), 0.01, 100, clip=False)
    ro = rollout(di, np.zeros(4), u, 0.01)
    np.testing.assert_allclose(sim.x, ro.x[0], rtol=0, atol=0)
    np.testing.assert_allclose(sim.final, [0.15594, 0.00495, 0.0, 0.0100], atol=5e-5)   # P2
    # A plain function of one state (nx,) works: simulate calls it one state at a time.
    K = np.array([[1.0, 0.0, 1.7, 0.0], [0.0, 1.0, 0.0, 1.7]])
    sim = simulate(di, lambda t, x: -K @ x, [1.0, 0.0, 0.0, 0.0], 0.01, 50)
    assert sim.u.shape == (50, 2)
    np.testing.assert_allclose(sim.u[0], [-0.5, 0.0])             # -1 clipped to the bound -0.5
    unclipped = simulate(di, lambda t, x: -K @ x, [1.0, 0.0, 0.0, 0.0], 0.01, 50, clip=False)
    np.testing.assert_allclose(unclipped.u[0], [-1.0, 0.0])


def test_noise_is_seeded():
    di = DoubleIntegrator()
    lqr = LQR(di, np.zeros(4), np.zeros(2), np.eye(4), np.eye(2))
    kw = dict(noise_std=[0.01, 0.01, 0.001, 0.001])
    a = simulate(di, lqr, np.ones(4), 0.01, 20, seed=3, **kw)
    b = simulate(di, lqr, np.ones(4), 0.01, 20, seed=3, **kw)
    c = simulate(di, lqr, np.ones(4), 0.01, 20, seed=4, **kw)
    np.testing.assert_array_equal(a.x, b.x)
    assert np.abs(a.x - c.x).max() > 1e-4
    clean = simulate(di, lqr, np.ones(4), 0.01, 20)
    # The first step's noise is the generator's first draws, scaled.
    w0 = np.random.default_rng(3).standard_normal((1, 20, 4))[0, 0] * kw["noise_std"]
    np.testing.assert_allclose(a.x[1] - clean.x[1], w0, atol=1e-12)


def test_distance_and_named_access():
    di = DoubleIntegrator()
    sim = simulate(di, np.zeros((3, 2)), [3.0, 4.0, 0.0, 0.0], 0.1, 3)
    np.testing.assert_allclose(sim.distance_to([0, 0]), 5.0)
    np.testing.assert_allclose(sim.state("x"), 3.0)
    assert sim.control("ay").shape == (3,)


@pytest.mark.parametrize(
    "kwargs, exception, match",
    [
        ({"x0": np.zeros((2, 4))}, DimensionError,
         r"`x0` must have shape \(4,\) \(one trajectory\)"),
        ({"x0": np.zeros(3)}, DimensionError, r"`x0` must have shape \(4,\)"),
        ({"steps": 0}, ValueError, r"`steps` must be >= 1"),
        ({"steps": 2.5}, TypeError, r"`steps` must be an integer"),
        ({"controller": None}, TypeError, r"`controller` must be a callable"),
        ({"dt": -0.1}, ValueError, r"`dt` must be finite and > 0"),
        ({"model": "di"}, TypeError, r"`model` must be an ocpkit Model"),
        ({"disturbance_mode": "before"}, ValueError, r"`disturbance_mode` must be one of"),
    ],
)
def test_bad_input(kwargs, exception, match):
    di = DoubleIntegrator()
    args = {"model": di, "controller": LQR(di, np.zeros(4), np.zeros(2), np.eye(4), np.eye(2)),
            "x0": np.zeros(4), "dt": 0.1, "steps": 5}
    args.update(kwargs)
    with pytest.raises(exception, match=match):
        simulate(args.pop("model"), args.pop("controller"), args.pop("x0"), args.pop("dt"),
                 args.pop("steps"), **args)
