"""GainScheduledLQR: agreement with LQR at a hover point, node lookup, failed Riccati nodes,
vectorized calls, and bad input.
"""

import types
import warnings

import numpy as np
import pytest

from ocpkit.controllers import LQR, GainScheduledLQR
from ocpkit.dynamics import DoubleIntegrator, PlanarQuadrotor
from ocpkit.errors import DimensionError, OCPDefinitionError, SolveError

Q_P3 = 100 * np.diag([1, 0.1, 1, 0.1, 0.1, 0.1])
R_P3 = np.eye(2)


def make_plan(x, u, tf=None, model=None):
    x = np.asarray(x, dtype=float)
    n = x.shape[0] - 1
    plan = types.SimpleNamespace(t=np.linspace(0.0, n if tf is None else tf, n + 1), x=x, u=u)
    if model is not None:
        plan.model = model
    return plan


def hover_plan(quad, n=10):
    uh = quad.hover_thrust
    return make_plan(np.tile([1.0, 0, 5.0, 0, 0, 0], (n + 1, 1)), np.full((n, 2), uh), 5.0, quad)


def curved_plan(n=20):
    """A double-integrator plan along a quarter circle (states differ from node to node)."""
    s = np.linspace(0, np.pi / 2, n + 1)
    x = np.stack([np.cos(s), np.sin(s), -np.sin(s), np.cos(s)], axis=1)
    u = np.stack([-np.cos(s[:-1]), -np.sin(s[:-1])], axis=1) * 0.4
    return make_plan(x, u, np.pi / 2)


def test_matches_lqr_at_a_hover_point():
    quad = PlanarQuadrotor()
    plan = hover_plan(quad)
    gs = GainScheduledLQR(quad, plan, Q_P3, R_P3)
    uh = quad.hover_thrust
    lqr = LQR(quad, plan.x[0], [uh, uh], Q_P3, R_P3)
    assert gs.gains.shape == (11, 2, 6)
    assert gs.riccati_ok.all()
    for K in gs.gains:
        np.testing.assert_allclose(K, lqr.K, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(gs.S[4], lqr.S, rtol=1e-12, atol=1e-12)
    X = plan.x[0] + 0.1 * np.random.default_rng(0).standard_normal((5, 6))
    for sched in ("nearest", "time"):
        ctrl = GainScheduledLQR(quad, plan, Q_P3, R_P3, schedule=sched)
        np.testing.assert_allclose(ctrl(1.3, X), lqr(1.3, X), rtol=1e-12)


def test_nearest_schedule_picks_nearest_node_and_feedforward():
    plan = curved_plan()
    gs = GainScheduledLQR(DoubleIntegrator(), plan, np.eye(4), np.eye(2), saturate=False)
    for j in (0, 7, 20):
        x = plan.x[j] + 1e-3
        assert gs.node(99.0, x) == j
        u_ff = plan.u[min(j, 19)]          # the final node uses the last nominal control
        np.testing.assert_allclose(gs(99.0, x), u_ff - gs.gains[j] @ (x - plan.x[j]), rtol=1e-12)
    np.testing.assert_allclose(gs.u_nominal[-1], plan.u[-1])
    # Vectorized call equals the loop.
    X = plan.x[::3] + 0.05 * np.random.default_rng(1).standard_normal((7, 4))
    U = gs(0.0, X)
    np.testing.assert_allclose(U, np.array([gs(0.0, x) for x in X]), rtol=1e-14)
    np.testing.assert_array_equal(gs.node(0.0, X), [gs.node(0.0, x) for x in X])


def test_time_schedule_is_floor_of_t_over_h_clipped():
    plan = curved_plan()
    h = plan.t[1]
    gs = GainScheduledLQR(DoubleIntegrator(), plan, np.eye(4), np.eye(2), schedule="time")
    x = np.zeros(4)
    cases = {-1.0: 0, 0.0: 0, 0.5 * h: 0, 3 * h: 3, 3.7 * h: 3, 19.99 * h: 19, 20 * h: 20, 50.0: 20}
    for t, j in cases.items():
        assert gs.node(t, x) == j, t
    # t accumulated as k * dt in floating point still lands on node k.
    assert all(gs.node(sum([h] * k), x) == k for k in range(21))


def test_failed_riccati_node_reuses_nearest_gain_with_warning():
    quad = PlanarQuadrotor()
    plan = hover_plan(quad)
    plan.u = plan.u.copy()
    plan.u[3] = 0.0            # zero thrust: x and vx uncontrollable at node 3
    match = r"node 3 \(t = 1\.5\); node 3 reuses the gain of node 2"
    with pytest.warns(RuntimeWarning, match=match):
        gs = GainScheduledLQR(quad, plan, Q_P3, R_P3)
    np.testing.assert_array_equal(np.flatnonzero(~gs.riccati_ok), [3])
    np.testing.assert_allclose(gs.gains[3], gs.gains[2])
    assert np.isnan(gs.S[3]).all()
    # The spec's case: the final node linearized at zero thrust. It takes the last control,
    # so only a plan whose last control is zero fails at nodes N-1 and N.
    plan.u[3] = quad.hover_thrust
    plan.u[-1] = 0.0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gs = GainScheduledLQR(quad, plan, Q_P3, R_P3)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2
    assert "node 9" in messages[0] and "node 10" in messages[1]
    np.testing.assert_allclose(gs.gains[10], gs.gains[8])


def test_all_nodes_failing_raises():
    quad = PlanarQuadrotor()
    plan = hover_plan(quad, n=3)
    plan.u = np.zeros((3, 2))
    with pytest.raises(SolveError, match="no stabilizing solution at any node"):
        GainScheduledLQR(quad, plan, Q_P3, R_P3)


def test_each_gain_stabilizes_its_linearization():
    di = DoubleIntegrator()
    plan = curved_plan()
    gs = GainScheduledLQR(di, plan, np.diag([1, 2, 3, 4]), np.diag([1.0, 0.5]))
    for i in np.flatnonzero(gs.riccati_ok):
        A, B = di.linearize(plan.x[i], gs.u_nominal[i])
        assert np.linalg.eigvals(A - B @ gs.gains[i]).real.max() < 0


DI = DoubleIntegrator()
GOOD = curved_plan()


@pytest.mark.parametrize(
    "kwargs, exception, match",
    [
        ({"Q": np.eye(6)}, DimensionError, r"`Q` must have shape \(4, 4\)"),
        ({"R": np.eye(1)}, DimensionError, r"`R` must have shape \(2, 2\)"),
        ({"Q": np.triu(np.ones((4, 4)))}, ValueError, r"`Q` must be symmetric"),
        ({"R": [[1.0, 2.0], [0.0, 1.0]]}, ValueError, r"`R` must be symmetric"),
        ({"R": np.zeros((2, 2))}, ValueError, r"`R` must be positive definite"),
        ({"plan": hover_plan(PlanarQuadrotor())}, OCPDefinitionError,
         r"`plan` was made for another model"),
        ({"plan": types.SimpleNamespace(x=GOOD.x, u=GOOD.u)}, TypeError,
         r"`plan` must have attributes t, x and u.*lacks t"),
        ({"plan": make_plan(GOOD.x[:, :3], GOOD.u)}, DimensionError,
         r"`plan.x` must have shape \(N\+1, 4\)"),
        ({"plan": make_plan(GOOD.x, GOOD.u[:-1])}, DimensionError,
         r"`plan.u` must have shape \(20, 2\)"),
        ({"schedule": "closest"}, ValueError,
         r"`schedule` must be one of 'nearest', 'time', got 'closest'"),
        ({"model": None}, TypeError, r"`model` must be an ocpkit Model"),
    ],
)
def test_bad_input(kwargs, exception, match):
    args = {"model": DI, "plan": GOOD, "Q": np.eye(4), "R": np.eye(2)}
    args.update(kwargs)
    with pytest.raises(exception, match=match):
        GainScheduledLQR(**args)


def test_plan_with_an_equal_model_is_accepted():
    plan = make_plan(GOOD.x, GOOD.u, model=DoubleIntegrator())   # another instance, same signature
    assert GainScheduledLQR(DI, plan, np.eye(4), np.eye(2)).gains.shape == (21, 2, 4)
