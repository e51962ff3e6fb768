"""Reference problem P3 end to end: the nominal plan, the open-loop run in the wind and the
gain-scheduled LQR closed loop reproduce the spec's numbers (examples/04).
"""

from pathlib import Path

import numpy as np
import pytest

from ocpkit.controllers import LQR
from ocpkit.errors import SolveError

NAME = "04_quadrotor_gain_scheduling"
K0_SPEC = [[7.0711, 6.0807, 7.0711, 4.6387, -25.0938, -5.4745],
           [-7.0711, -6.0807, 7.0711, 4.6387, 25.0938, 5.4745]]


@pytest.fixture(scope="module")
def ex(import_example):
    return import_example(NAME)


@pytest.fixture(scope="module")
def plan(ex):
    return ex.solve_quadrotor_plan()


@pytest.fixture(scope="module")
def runs(ex, plan):
    return ex.track_in_wind(plan)


def test_plan_matches_reference(ex, plan):
    assert plan.success, plan.message
    assert plan.tf == pytest.approx(8.534734, rel=1e-3)
    assert plan.cost == pytest.approx(11.172333, rel=1e-3)
    clearance = np.hypot(plan.state("x") - 5.0, plan.state("y") - 5.0)
    assert clearance.min() >= 3.0 - 1e-6
    lo, hi = plan.model.control_bounds_arrays()
    assert np.all(plan.u >= lo - 1e-8) and np.all(plan.u <= hi + 1e-8)
    assert plan.u.min() == pytest.approx(11.68, abs=0.01)
    assert plan.u.max() == pytest.approx(12.98, abs=0.01)
    np.testing.assert_allclose(plan.x[0], ex.START, atol=1e-8)
    np.testing.assert_allclose(plan.x[-1], ex.GOAL, atol=1e-8)


def test_gains_along_the_plan(ex, plan, runs):
    gs = runs[2]
    assert gs.gains.shape == (51, 2, 6)
    np.testing.assert_allclose(gs.gains[0], K0_SPEC, atol=1e-3)
    assert gs.riccati_ok.all()        # the final node borrows the last control and succeeds
    for i in np.flatnonzero(gs.riccati_ok):
        A, B = plan.model.linearize(plan.x[i], gs.u_nominal[i])
        assert np.linalg.eigvals(A - B @ gs.gains[i]).real.max() < 0, i
    # The same gain from a plain LQR at node 0.
    lqr = LQR(plan.model, plan.x[0], plan.u[0], ex.Q, ex.R)
    np.testing.assert_allclose(lqr.K, gs.gains[0], rtol=1e-10)
    # The spec's warning case: the final hover node linearized at zero thrust has no
    # stabilizing Riccati solution.
    with pytest.raises(SolveError):
        LQR(plan.model, ex.GOAL, [0.0, 0.0], ex.Q, ex.R)


def test_open_and_closed_loop_in_the_wind(ex, runs):
    open_loop, closed_loop, _ = runs
    ol_err = np.linalg.norm(open_loop.final - ex.GOAL)
    ol_min = open_loop.distance_to(ex.CENTRE).min()
    cl_err = np.linalg.norm(closed_loop.final - ex.GOAL)
    cl_min = closed_loop.distance_to(ex.CENTRE).min()
    assert ol_err == pytest.approx(8.58, rel=0.02)
    assert ol_min < 3.0 and ol_min == pytest.approx(1.84, rel=0.01)
    assert cl_err == pytest.approx(0.875, rel=0.02)
    assert cl_min == pytest.approx(2.671, rel=0.01)


def test_closed_loop_controller_vectorized_on_the_run(runs):
    _, closed_loop, gs = runs
    X = closed_loop.x[:-1]
    U = gs(0.0, X)
    np.testing.assert_allclose(U, np.array([gs(0.0, x) for x in X]), rtol=1e-14)
    np.testing.assert_allclose(U, closed_loop.u, rtol=1e-12)   # nearest schedule ignores t


def test_time_schedule_also_tracks(ex, plan, runs):
    open_loop = runs[0]
    _, timed, gs = ex.track_in_wind(plan, schedule="time")
    assert gs.schedule == "time"
    err = np.linalg.norm(timed.final - ex.GOAL)
    assert err < 0.1 * np.linalg.norm(open_loop.final - ex.GOAL)
    assert timed.distance_to(ex.CENTRE).min() > 1.5 + 1.0      # clear of the disk + half-length


def test_straight_line_guess_lands_on_another_local_optimum(ex):
    # Documented in the example: IPOPT from the homework's straight line finds a worse
    # local optimum; the bump guess is what selects the reference.
    sol = ex.solve_quadrotor_plan(guess="straight_line")
    assert sol.success
    assert sol.cost > 11.172333 * 1.001


def test_example_main(ex, tmp_path, capsys):
    res = ex.main(["--out", str(tmp_path)])
    assert res["plan"]["tf"] == pytest.approx(8.534734, rel=1e-3)
    assert res["open_loop"]["final_error"] == pytest.approx(8.58, rel=0.02)
    assert res["closed_loop"]["final_error"] == pytest.approx(0.875, rel=0.02)
    assert res["closed_loop"]["closest_approach"] == pytest.approx(2.671, rel=0.01)
    np.testing.assert_allclose(res["K0"], K0_SPEC, atol=1e-3)
    assert res["riccati_failed_nodes"] == []
    assert len(res["figures"]) == 2 and all(Path(f).is_file() for f in res["figures"])
    out = capsys.readouterr().out
    assert "K_0 =" in out and "GS-LQR (nearest): final error 0.875" in out
    # The homework's plan is called inaccurate, with its numbers; the accurate one beside it.
    hw, acc = res["verdicts"]["homework"], res["verdicts"]["accurate"]
    assert not hw["accurate"] and hw["path_violation"] == pytest.approx(0.81, abs=0.02)
    assert hw["final_error"] > 0.05
    assert acc["accurate"] and acc["final_error"] < 1e-4 and acc["path_relative"] <= 1e-3
    assert res["accurate_plan"]["success"]
    assert "the homework's plan (Euler, N = 50) is INACCURATE" in out
    assert "plan accurate by re-simulation" in out


def test_nearest_schedule_stalls_off_lockstep_time_schedule_does_not(ex, plan):
    # Documented in GainScheduledLQR: with dt = h / 10 the nearest-state rule keeps picking
    # the start hover's node; the time-indexed rule tracks.
    from ocpkit.controllers import GainScheduledLQR, simulate
    from ocpkit.dynamics import WindField

    wind, dt = WindField.homework(), plan.tf / plan.N / 10
    errors = {}
    for schedule in ("nearest", "time"):
        gs = GainScheduledLQR(plan.model, plan, ex.Q, ex.R, schedule=schedule)
        sim = simulate(plan.model, gs, ex.START, dt, 10 * plan.N, disturbance=wind,
                       disturbance_mode="after_step")
        errors[schedule] = np.linalg.norm(sim.final - ex.GOAL)
    assert errors["nearest"] > 10.0
    assert errors["time"] < 0.7
