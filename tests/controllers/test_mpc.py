"""MPC: against the finite-horizon Riccati law, warm starts on iteration counts, failures, reset."""

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers import MPC, simulate
from ocpkit.dynamics import DoubleIntegrator, Model, rollout
from ocpkit.errors import DimensionError, OptionError, SolveError
from ocpkit.ocp import OCP, MultipleShooting

H, N = 0.1, 10
Q = np.diag([1.0, 2.0, 0.5, 0.3])
R = np.diag([0.4, 0.7])
QF = np.diag([5.0, 4.0, 3.0, 2.0])


def _linear_mpc_ocp():
    di = DoubleIntegrator(a_max=1e3)  # bounds far away: no active constraint
    ocp = OCP(di, horizon=H * N)
    x_of = lambda x: ca.vertcat(*[x[n] for n in di.state_names])  # noqa: E731
    u_of = lambda u: ca.vertcat(*[u[n] for n in di.control_names])  # noqa: E731
    ocp.minimize(running=lambda x, u: ca.bilin(ca.DM(Q), x_of(x)) + ca.bilin(ca.DM(R), u_of(u)),
                 terminal=lambda xf, tf: ca.bilin(ca.DM(QF), x_of(xf)))
    return di, ocp


def _riccati_gain():
    """K_0 of the discrete finite-horizon LQR of the Euler-discretized double integrator with
    the transcription's left Riemann sum ``sum_k h (x'Qx + u'Ru) + x_N' QF x_N``.
    """
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    B = np.zeros((4, 2))
    B[2, 0] = B[3, 1] = 1.0
    Ad, Bd = np.eye(4) + H * A, H * B
    P = QF
    for _ in range(N):
        K = np.linalg.solve(H * R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
        P = H * Q + Ad.T @ P @ (Ad - Bd @ K)
    return K


@pytest.mark.parametrize("solver, options, real_time", [
    ("ipopt", None, False),
    ("fatrop", None, False),
    ("sqpmethod", None, False),
    ("sqpmethod", {"qpsol": "qrqp"}, True),  # one SQP step solves a linear-quadratic problem
    ("sqpmethod", None, True),  # the same step with qpOASES
])
def test_mpc_on_a_linear_system_is_the_finite_horizon_riccati_law(solver, options, real_time):
    di, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N, integrator="euler"), solver=solver,
              solver_options=options, real_time=real_time)
    K0 = _riccati_gain()
    sim = simulate(di, mpc, [1.0, -0.5, 0.3, 0.8], dt=H, steps=15, method="euler", clip=False)
    expected = -sim.x[:-1] @ K0.T
    assert np.abs(sim.u - expected).max() < 1e-6
    assert np.abs(expected).max() > 0.5  # the law is not trivially zero
    assert not mpc.failures and len(mpc.stats) == 15


def _p3_run(steps=30, **kw):
    from ocpkit.bench.mpc_reference import p3_mpc, run_p3_mpc

    controller = p3_mpc("ipopt", **kw)
    run_p3_mpc(controller, steps=steps, dt=0.1)
    return controller.mpc


def test_shifted_warm_start_with_multipliers_takes_fewer_iterations_than_cold():
    its, failed = {}, {}
    for mode in ("shift", "primal", "cold"):
        mpc = _p3_run(warm_start=mode)
        its[mode] = np.array([s.iterations for s in mpc.stats])
        failed[mode] = {round(f.t / 0.1) for f in mpc.failures}
    assert not failed["shift"] and not failed["primal"]
    both = [k for k in range(1, 30) if k not in failed["cold"]]  # after the first solve
    assert len(both) >= 20
    assert its["shift"][both].sum() < 0.5 * its["cold"][both].sum()
    assert its["shift"][both].sum() < its["primal"][both].sum()
    assert np.median(its["shift"][1:]) <= 6


def test_a_failed_replan_applies_the_shifted_plan_and_is_recorded():
    di = DoubleIntegrator(a_max=1.0)
    ocp = OCP(di, horizon=1.0)
    cap = ocp.parameter("x_max", 10.0)
    ocp.minimize(running=lambda x, u: (x["x"] - 1.0) ** 2 + 0.1 * (u["ax"] ** 2 + u["ay"] ** 2))
    ocp.subject_to_path(lambda x, u: x["x"] <= cap)
    mpc = MPC(ocp, MultipleShooting(N=10, integrator="euler"), solver="ipopt")
    x = np.array([0.0, 0.0, 0.5, 0.0])
    mpc(0.0, x)
    previous = mpc.plan
    assert previous.success
    mpc.set_parameter("x_max", -5.0)  # x_1 = x_0 + h vx_0 = 0.05 > -5: infeasible
    u = mpc(0.1, x)
    assert len(mpc.failures) == 1
    f = mpc.failures[0]
    assert f.t == 0.1 and f.applied == "shifted plan" and "Infeasible" in f.status
    np.testing.assert_allclose(u, previous.u[1], atol=1e-12)  # the old plan one step on
    assert not mpc.plan.success and len(mpc.stats) == 2
    u2 = mpc(0.2, x)  # still failing: the old plan two steps on
    np.testing.assert_allclose(u2, previous.u[2], atol=1e-12)
    mpc.set_parameter("x_max", 10.0)
    mpc(0.3, x)
    assert mpc.plan.success and len(mpc.failures) == 2


def test_an_infeasible_real_time_step_applies_the_shifted_plan_and_is_recorded():
    di = DoubleIntegrator(a_max=1.0)
    ocp = OCP(di, horizon=1.0)
    cap = ocp.parameter("x_max", 10.0)
    ocp.minimize(running=lambda x, u: (x["x"] - 1.0) ** 2 + 0.1 * (u["ax"] ** 2 + u["ay"] ** 2))
    ocp.subject_to_path(lambda x, u: x["x"] <= cap)
    mpc = MPC(ocp, MultipleShooting(N=10, integrator="euler"), solver="sqpmethod",
              solver_options={"qpsol": "qrqp"},
              real_time=True)
    x = np.array([0.0, 0.0, 0.5, 0.0])
    mpc(0.0, x)
    previous = mpc.plan
    assert previous.success and not mpc.failures
    mpc.set_parameter("x_max", -5.0)  # the linearized constraints cannot hold: the QP fails
    u = mpc(0.1, x)
    assert len(mpc.failures) == 1
    f = mpc.failures[0]
    assert f.t == 0.1 and f.applied == "shifted plan" and f.status == "QP_Failed"
    np.testing.assert_allclose(u, previous.u[1], atol=1e-12)  # the old plan one step on
    mpc.set_parameter("x_max", 10.0)
    mpc(0.2, x)
    assert len(mpc.failures) == 1 and mpc.stats[-1].max_violation < 1e-6


def test_on_failure_raise_and_iterate():
    di = DoubleIntegrator(a_max=1.0)
    ocp = OCP(di, horizon=1.0)
    cap = ocp.parameter("x_max", -5.0)
    ocp.minimize(running=lambda x, u: u["ax"] ** 2 + u["ay"] ** 2)
    ocp.subject_to_path(lambda x, u: x["x"] <= cap)
    x = np.array([0.0, 0.0, 0.5, 0.0])
    with pytest.raises(SolveError, match="MPC re-plan at t = 0 failed"):
        MPC(ocp, MultipleShooting(N=5, integrator="euler"), on_failure="raise")(0.0, x)
    mpc = MPC(ocp, MultipleShooting(N=5, integrator="euler"))
    u = mpc(0.0, x)  # no previous plan: the iterate, recorded
    assert mpc.failures[0].applied == "iterate" and np.all(np.isfinite(u))


def test_simulate_calls_reset_and_a_stack_of_states_is_refused():
    di, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N, integrator="euler"))
    x0 = [1.0, -0.5, 0.3, 0.8]
    a = simulate(di, mpc, x0, dt=H, steps=5, method="euler")
    first_iterations = mpc.stats[0].iterations
    b = simulate(di, mpc, x0, dt=H, steps=5, method="euler")
    assert len(mpc.stats) == 5  # reset between the runs: one record per call of this run
    assert mpc.stats[0].iterations == first_iterations  # a cold first solve again
    np.testing.assert_allclose(a.u, b.u, atol=1e-12)
    with pytest.raises(DimensionError, match="stateful"):
        mpc(0.0, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="n_rollouts"):
        rollout(di, x0, mpc, H, steps=3, n_rollouts=2)


def test_a_controller_with_reset_is_reset_by_simulate_and_rollout():
    class Counting:
        vectorized = False

        def __init__(self):
            self.resets = 0
            self.calls = 0

        def reset(self):
            self.resets += 1
            self.calls = 0

        def __call__(self, t, x):
            self.calls += 1
            return np.zeros(2)

    di = DoubleIntegrator()
    c = Counting()
    simulate(di, c, np.zeros(4), 0.1, 7)
    assert (c.resets, c.calls) == (1, 7)
    rollout(di, np.zeros(4), c, 0.1, steps=4)
    assert (c.resets, c.calls) == (2, 4)


def test_set_parameter_between_calls_builds_nothing_and_takes_effect():
    di = DoubleIntegrator(a_max=1e3)
    ocp = OCP(di, horizon=1.0)
    ref = ocp.parameter("ref", 0.0)
    ocp.minimize(running=lambda x, u: 10 * (x["x"] - ref) ** 2 + u["ax"] ** 2 + u["ay"] ** 2)
    mpc = MPC(ocp, MultipleShooting(N=10, integrator="euler"))
    builds, nlp, warm = ocp.n_builds, mpc.nlp, mpc._warm
    x = np.zeros(4)
    assert np.abs(mpc(0.0, x)).max() < 1e-8  # at the reference: nothing to do
    mpc.set_parameter("ref", 1.0)
    u = mpc(0.1, x)
    assert u[0] > 0.1  # pushes towards the new reference
    assert ocp.n_builds == builds and mpc.nlp is nlp and mpc._warm is warm
    assert mpc.plan.params["ref"][0] == 1.0


def test_sampling_time_holds_the_control_between_replans():
    di, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N, integrator="euler"))
    assert mpc.sampling_time == pytest.approx(H)
    sim = simulate(di, mpc, [1.0, -0.5, 0.3, 0.8], dt=H / 10, steps=30, method="rk4")
    assert len(mpc.stats) == 3  # t = 0, 0.1, 0.2
    for k in range(3):
        block = sim.u[10 * k:10 * (k + 1)]
        assert np.ptp(block, axis=0).max() == 0.0


def test_time_parameter_is_set_to_the_call_time():
    di = DoubleIntegrator(a_max=1e3)
    ocp = OCP(di, horizon=1.0)
    t0 = ocp.parameter("t0", 0.0)
    ocp.minimize(running=lambda x, u: (x["x"] - ca.sin(t0)) ** 2 + u["ax"] ** 2 + u["ay"] ** 2)
    mpc = MPC(ocp, MultipleShooting(N=10, integrator="euler"), time_parameter="t0")
    mpc(0.7, np.zeros(4))
    assert ocp.parameters["t0"][0] == 0.7 and mpc.plan_time == 0.7
    assert mpc(1.5, np.zeros(4))[0] > 0  # sin(1.5) > 0: accelerate towards it


@pytest.mark.parametrize("kwargs, error, match", [
    ({"on_failure": "ignore"}, ValueError, "on_failure"),
    ({"warm_start": "lukewarm"}, ValueError, "warm_start"),
    ({"max_iter": 0}, ValueError, "max_iter"),
    ({"max_time": 0.001, "solver": "fatrop"}, OptionError, "max_time"),
    ({"real_time": True, "solver": "ipopt"}, OptionError, "real_time"),
    ({"time_parameter": "clock"}, OptionError, "time_parameter"),
    ({"sampling_time": -1.0}, ValueError, "sampling_time"),
])
def test_bad_arguments(kwargs, error, match):
    _, ocp = _linear_mpc_ocp()
    with pytest.raises(error, match=match):
        MPC(ocp, MultipleShooting(N=N, integrator="euler"), **kwargs)


def test_measured_initial_state_skips_state_path_rows_at_node_zero_only():
    m = Model(states=["p"], controls=["u"], ode=lambda x, u, p: u["u"])
    ocp = OCP(m, horizon=1.0)
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    ocp.subject_to_path(lambda x, u: [x["p"] >= 1.0, u["u"] <= 2.0])
    nlp = ocp.build(MultipleShooting(N=4, integrator="euler"), measured_initial=True)
    labels = nlp.maps.row_labels
    assert "path constraint 0 at node 0" not in labels
    assert "path constraint 1 at node 0" in labels  # involves u_0
    assert "path constraint 0 at node 1" in labels
    # The statement itself is unchanged: a plain solve still has every row.
    assert "path constraint 0 at node 0" in ocp.build(MultipleShooting(N=4,
                                                                       integrator="euler")).maps.row_labels
    mpc = MPC(ocp, MultipleShooting(N=4, integrator="euler"))
    u = mpc(0.0, np.array([1.0 - 1e-5]))  # a measured state just inside the constraint
    assert mpc.plan.success and u[0] > 0


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_free_horizon_mpc_shrinks_its_horizon(solver):
    from ocpkit.ocp import FreeTime

    di = DoubleIntegrator(a_max=1.0)
    ocp = OCP(di, horizon=FreeTime(guess=3.0, lower=0.2, upper=20.0))
    ocp.final_state([0.0, 0.0, 0.0, 0.0])
    ocp.minimize(running=lambda x, u: 0.1 * (u["ax"] ** 2 + u["ay"] ** 2),
                 terminal=lambda xf, tf: tf)
    with pytest.raises(ValueError, match="sampling_time"):
        MPC(ocp, MultipleShooting(N=20, integrator="rk4"), solver=solver)
    mpc = MPC(ocp, MultipleShooting(N=20, integrator="rk4"), solver=solver, sampling_time=0.1)
    x, tfs, states = np.array([1.0, -0.5, 0.0, 0.0]), [], []
    for k in range(8):
        states.append(x.copy())
        mpc(0.1 * k, x)
        tfs.append(mpc.plan.tf)
        x = mpc.plan.x_at(0.1)  # the plant follows the plan's own prediction
    assert not mpc.failures
    np.testing.assert_allclose(np.diff(tfs), -0.1, atol=0.015)  # time to go shrinks with time
    # the warm re-plans take fewer iterations than cold solves from the same states
    fresh = MPC(ocp, MultipleShooting(N=20, integrator="rk4"), solver=solver, sampling_time=0.1)
    cold = []
    for k in range(1, 8):
        fresh.reset()
        fresh(0.1 * k, states[k])
        cold.append(fresh.stats[-1].iterations)
    assert sum(s.iterations for s in mpc.stats[1:]) < sum(cold)


def test_iteration_budget_bounds_each_warm_replan():
    mpc = _p3_run(steps=15, max_iter=2)
    its = [s.iterations for s in mpc.stats]
    assert its[0] > 2  # the cold first solve keeps the solver's own limit
    assert max(its[1:]) <= 2
    # Every warm re-plan converged, or was applied as feasible (`limited`), or failed with
    # the shifted plan applied; the last happens here: two IPOPT steps on P3 are not enough.
    converged = sum(1 for s in mpc.stats[1:] if s.iterations < 2)
    assert converged + len(mpc.limited) + len(mpc.failures) >= 14
    assert mpc.failures and all(f.applied == "shifted plan" for f in mpc.failures)
    assert {f.status for f in mpc.failures} == {"Maximum_Iterations_Exceeded"}
    for t in mpc.limited:
        assert mpc.stats[round(t / 0.1)].max_violation <= 1e-6


def test_a_feasible_iterate_stopped_by_the_budget_is_applied():
    di, ocp = _linear_mpc_ocp()  # linear constraints: one Newton step makes them hold
    # IPOPT's step (its re-plans start at a barrier parameter of 1e-9)
    mpc = MPC(ocp, MultipleShooting(N=N, integrator="euler"), solver="ipopt", max_iter=1)
    sim = simulate(di, mpc, [1.0, -0.5, 0.3, 0.8], dt=H, steps=10, method="euler", clip=False)
    assert not mpc.failures and len(mpc.limited) >= 5
    assert max(s.iterations for s in mpc.stats[1:]) <= 1
    expected = -sim.x[:-1] @ _riccati_gain().T
    assert np.abs(sim.u - expected).max() < 1e-6  # one interior-point step from the shift


@pytest.mark.parametrize("make", [
    lambda n: __import__("ocpkit.ocp", fromlist=["x"]).DirectCollocation(N=n),
    lambda n: __import__("ocpkit.ocp", fromlist=["x"]).SingleShooting(N=2 * n, integrator="rk4"),
], ids=["collocation", "single shooting"])
def test_mpc_with_other_transcriptions_converges_to_the_continuous_riccati_law(make):
    """Fine transcriptions of the LQ problem: the first control tends to -K(0) x of the
    continuous finite-horizon LQR (TVLQR on the LTI system, itself checked against the
    Riccati solution in test_tvlqr.py), at first order in the step (the first control is
    the held value over the first interval, not the value at t = 0).
    """
    from types import SimpleNamespace

    from ocpkit.controllers import TVLQR

    di, ocp = _linear_mpc_ocp()
    rest = SimpleNamespace(t=np.linspace(0, H * N, 5), x=np.zeros((5, 4)), u=np.zeros((4, 2)))
    x = np.array([1.0, -0.5, 0.3, 0.8])
    u_ref = -TVLQR(di, rest, Q, R, Qf=QF).gain(0.0) @ x
    errors = []
    for n in (20, 80):
        mpc = MPC(ocp, make(n), sampling_time=0.05)
        errors.append(np.abs(mpc(0.0, x) - u_ref).max())
        assert not mpc.failures
    assert 3.0 < errors[0] / errors[1] < 5.0  # first order: 4x the intervals, 1/4 the error
    assert errors[1] < 0.01 * np.abs(u_ref).max()


def _tracking_ocp(with_parameter: bool):
    di = DoubleIntegrator(a_max=1e3)
    ocp = OCP(di, horizon=1.0)
    t = ocp.t
    if with_parameter:  # the user's clock: ocp.t relative, t0 + ocp.t absolute
        t = ocp.parameter("t0", 0.0) + t
    ocp.minimize(running=lambda x, u: (x["x"] - ca.sin(t)) ** 2 + 0.01 * u["ax"] ** 2
                 + x["y"] ** 2 + 0.01 * u["ay"] ** 2)
    return ocp


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_ocp_t_is_absolute_time_in_an_mpc(solver):
    """`ocp.t` inside an MPC is the call's time plus the time in the plan: the same
    controls as a user's `time_parameter` clock, with nothing rebuilt between calls.
    """
    tr = MultipleShooting(N=10, integrator="rk4")
    absolute = _tracking_ocp(False)
    mpc = MPC(absolute, tr, solver)
    ref = MPC(_tracking_ocp(True), tr, solver, time_parameter="t0")
    builds = absolute.n_builds
    x = np.array([0.1, 0.0, 0.2, 0.0])
    for t in (0.0, 0.4, 1.3, 2.9):
        np.testing.assert_allclose(mpc(t, x), ref(t, x), rtol=0, atol=1e-7)
        assert mpc.plan.success and mpc.plan_time == t
    assert absolute.n_builds == builds
    assert mpc.nlp.p.numel() == 1  # the start time, a number at each solve
    # the reference moves with the call time: at t = 2.9, sin falls, so the plan brakes
    assert mpc(2.9, x)[0] < mpc(0.0, x)[0]


def test_mpc_tracks_a_time_varying_reference_in_absolute_time():
    from ocpkit.controllers import simulate

    ocp = _tracking_ocp(False)
    mpc = MPC(ocp, MultipleShooting(N=10, integrator="rk4"))
    sim = simulate(ocp.model, mpc, np.zeros(4), dt=0.1, steps=60)
    err = sim.x[:, 0] - np.sin(sim.t)
    assert np.all(np.isfinite(err))
    assert np.abs(err[sim.t >= 2.0]).max() < 0.03  # measured 0.021 after the transient


@pytest.mark.parametrize("t, x, error, match", [
    (float("nan"), [1.0, 0.0, 0.0, 0.0], ValueError, "`t` must be finite"),
    ("soon", [1.0, 0.0, 0.0, 0.0], ValueError, "`t` must be a number"),
    (0.0, [np.nan, 0.0, 0.0, 0.0], DimensionError, "`x` must be finite"),
    (0.0, [1.0, 0.0], DimensionError, r"`x` must have shape \(4,\)"),
])
def test_a_bad_measurement_is_refused_before_any_replan(t, x, error, match):
    _, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N, integrator="euler"))
    with pytest.raises(error, match=match):
        mpc(t, x)
    assert not mpc.stats  # no solver ran


def test_bounds_changed_between_calls_apply_to_the_next_replan():
    """The MPC assembles its bounds once and again only when the OCP's numbers change."""
    di, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N, integrator="euler"), solver="ipopt")
    x = np.array([1.0, -0.5, 0.3, 0.8])
    free = mpc(0.0, x)
    assert np.abs(free - (-_riccati_gain() @ x)).max() < 1e-6
    assert np.abs(free).max() > 0.5
    ocp.bound_control("ax", -0.2, 0.2)
    ocp.bound_control("ay", -0.2, 0.2)
    mpc.reset()
    held = mpc(0.0, x)
    assert np.abs(held).max() == pytest.approx(0.2, abs=1e-7)  # the new bound is active
    assert mpc.plan.u.min() >= -0.2 - 1e-7 and mpc.plan.u.max() <= 0.2 + 1e-7
    ocp.bound_control("ax", -1e3, 1e3)
    ocp.bound_control("ay", -1e3, 1e3)
    mpc.reset()
    np.testing.assert_allclose(mpc(0.0, x), free, atol=1e-8)  # and back


def _cart_with_variable(x0=None):
    """A cart held near a set point k that is itself optimized (k in [0.5, 2], preferring 1.5)."""
    cart = Model(["pos", "vel"], ["force"], lambda x, u, p: ca.vertcat(x["vel"], u["force"]),
                 control_bounds={"force": (-1.0, 1.0)})
    ocp = OCP(cart, horizon=1.0)
    k = ocp.variable("k", guess=1.0, lower=0.5, upper=2.0)
    ocp.minimize(running=lambda x, u: (x["pos"] - k) ** 2 + x["vel"] ** 2 + 0.1 * u["force"] ** 2,
                 terminal=lambda xf, tf: 0.5 * (k - 1.5) ** 2)
    if x0 is not None:
        ocp.initial_state(x0)
    return cart, ocp


@pytest.mark.parametrize("solver", ["ipopt", "fatrop", "sqpmethod"])
def test_mpc_optimizes_a_design_variable_as_ocp_solve_does(solver):
    tr = MultipleShooting(N=10, integrator="rk4")
    x0 = np.array([0.2, 0.0])
    cart, ocp = _cart_with_variable()
    mpc = MPC(ocp, tr, solver=solver)
    u = mpc(0.0, x0)
    ref = _cart_with_variable(x0)[1].solve(tr, solver)
    assert mpc.plan.success and ref.success
    np.testing.assert_allclose(u, ref.u[0], atol=1e-6)
    k = mpc.plan.variables["k"][0]
    assert k == pytest.approx(ref.variables["k"][0], abs=1e-6)
    assert 0.5 < k < 1.5  # between the set point it tracks from and the one it prefers
    sim = simulate(cart, mpc, x0, dt=0.1, steps=8, method="rk4")
    assert not mpc.failures and len(mpc.stats) == 8
    ks = mpc.plan.variables["k"][0]
    assert 0.5 <= ks <= 2.0 and sim.final[0] > x0[0]  # moving towards k, within its bounds
