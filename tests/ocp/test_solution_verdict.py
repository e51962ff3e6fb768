"""`Solution.verdict`, `check`, `report` and the repr (issue 24): an exact plan is accurate,
the cart-pole's MS-RK4 plan at N = 50 is not, and its final miss is named.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting, Trajectory
from tests._cartpole import swing_up


def _cubic_ocp() -> OCP:
    """x'' = u from rest at 0 to rest at 1 in 1 s, min int u^2: x = 3t^2 - 2t^3 (a cubic),
    u = 6 - 12t, cost 12; Radau collocation of degree 3 holds it exactly.
    """
    di = Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]])
    ocp = OCP(di, horizon=1.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    return ocp


def test_an_exact_plan_is_accurate_and_says_so_once_judged():
    sol = _cubic_ocp().solve(DirectCollocation(N=4))
    assert sol.success and sol.cost == pytest.approx(12.0, rel=1e-8)
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(sol.x_at(t)[:, 0], 3 * t ** 2 - 2 * t ** 3, atol=1e-9)
    assert "accurate" not in repr(sol) and sol._verdict is None  # repr stays cheap
    v = sol.verdict
    assert v.accurate and v.warnings == () and v.final_error < 1e-8
    assert sol.verdict is v  # cached
    assert repr(sol).endswith(", accurate)")
    # A tolerance below the re-simulation's own error (CVODES at 1e-10) rejects it.
    tight = sol.check(final_tol=1e-14)
    assert not tight.accurate and tight.final_tol == 1e-14 and sol.verdict is tight
    assert "INACCURATE" in repr(sol)


def test_the_cartpole_shooting_plan_is_inaccurate_with_its_miss_named():
    sol = swing_up().solve(MultipleShooting(N=50, integrator="rk4"), solver="ipopt")
    assert sol.success
    v = sol.verdict
    assert not v.accurate and len(v.warnings) == 1 and v.path_violation is None
    # measured: the pole's rate omega misses by 0.0091 rad/s, more than theta or v
    assert v.final_error == pytest.approx(0.0091, abs=5e-4)
    assert list(v.final_miss)[0] == "omega"
    assert v.final_miss["omega"] == pytest.approx(v.final_error, rel=1e-12)
    assert "misses the planned final state by 0.009" in v.warnings[0]
    assert ": omega by 0.009" in v.warnings[0]
    assert repr(sol).endswith(", INACCURATE)")
    # The tolerance is the only judge: 1e-2 accepts the same re-simulation.
    assert sol.check(final_tol=1e-2).accurate and repr(sol).endswith(", accurate)")
    assert sol.check().final_tol == 1e-2  # kept until changed
    report = sol.report()
    lines = report.splitlines()
    assert lines[0] == "Solution: success (Solve_Succeeded)"
    assert f"{sol.stats.n_variables} variables, {sol.stats.n_constraints} constraints" in report
    assert "N=50 (MultipleShooting(N=50, integrator='rk4', substeps=1)), solver ipopt" in report
    assert f"iterations  {sol.stats.iterations}" in report
    assert "verdict     plan accurate by re-simulation (cvodes)" in report


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), "1e-3"])
def test_check_rejects_a_bad_tolerance(bad):
    sol = _cubic_ocp().solve(DirectCollocation(N=2))
    with pytest.raises(ValueError, match="`path_tol` must be"):
        sol.check(path_tol=bad)
    with pytest.raises(ValueError, match="`final_tol` must be"):
        sol.check(final_tol=bad)


def test_a_nan_defect_is_never_accurate():
    sol = _cubic_ocp().solve(DirectCollocation(N=2))
    sol.stats.resim = {"method": "cvodes", "refine": 10, "node_error": float("nan"),
                       "final_error": float("nan"), "max_path_violation": None,
                       "max_path_relative": None, "final_miss": {"x": float("nan")}}
    assert not sol.verdict.accurate


def test_a_failed_solve_reports_its_violations_by_name():
    bad = _cubic_ocp()
    bad.bound_control("u", -1.0, 1.0)  # |u| <= 1 cannot move 1 m in 1 s and stop
    sol = bad.solve(MultipleShooting(N=10, integrator="rk4"))
    assert not sol.success
    report = sol.report()
    assert report.splitlines()[0] == f"Solution: FAILED ({sol.status})"
    assert f"violations  {len(sol.violations)}, the worst:" in report
    assert str(sol.violations[0]) in report


def test_a_trajectory_verdict_judges_every_phase():
    di = Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]])
    a = OCP(di, horizon=FreeTime(guess=1.0, lower=0.1, upper=5.0))
    a.initial_state([0.0, 0.0])
    a.final_state(x=0.5)
    a.bound_control("u", -1.0, 1.0)
    a.minimize(terminal=lambda xf, tf: tf)
    b = OCP(di, horizon=FreeTime(guess=1.0, lower=0.1, upper=5.0))
    b.final_state([1.0, 0.0])
    b.bound_control("u", -1.0, 1.0)
    b.minimize(terminal=lambda xf, tf: tf)
    tsol = Trajectory([a, b]).solve(DirectCollocation(N=4))
    assert tsol.success and tsol.tf == pytest.approx(2.0, abs=1e-6)  # bang-bang: 1 s + 1 s
    assert "accurate" not in repr(tsol)
    v = tsol.verdict  # u = +1 then -1: each phase's plan is exact
    assert v.accurate and v.final_error < 1e-8
    assert repr(tsol).endswith(", accurate)")
    assert v.final_error == max(s.verdict.final_error for s in tsol.phases)
    tight = tsol.check(final_tol=1e-15)
    assert not tight.accurate and all(w.startswith("phase ") for w in tight.warnings)
    report = tsol.report()
    assert report.splitlines()[0] == f"TrajectorySolution: success ({tsol.status})"
    assert "  phase 0     t0=0 s, duration 1 s, N=4" in report
    assert "  phase 1     t0=1 s, duration 1 s, N=4" in report
    assert "verdict     plan INACCURATE" in report


def test_no_objective_is_a_feasibility_problem_and_a_failure_hints_at_it():
    from ocpkit.dynamics import Model as _Model

    di = _Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]])
    ocp = OCP(di, horizon=1.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.bound_control("u", -8.0, 8.0)
    sol = ocp.solve(MultipleShooting(N=10))
    assert sol.success and sol.cost == 0.0
    np.testing.assert_allclose(sol.x[-1], [1.0, 0.0], atol=1e-8)
    assert sol.message.endswith("; no objective: a feasibility problem, this is one feasible "
                                "point of many")
    ocp.bound_control("u", -1.0, 1.0)  # 1 m in 1 s from rest to rest needs |u| >= 4
    fail = ocp.solve(MultipleShooting(N=10))
    assert not fail.success
    assert "the problem has no objective (a feasibility problem" in fail.message
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    assert "objective" not in ocp.solve(MultipleShooting(N=10)).message
