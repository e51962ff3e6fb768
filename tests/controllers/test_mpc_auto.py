"""MPC under ``solver="auto"``: the re-plans' pick, and IPOPT solving again a re-plan the pick
failed, within that step, from the same start.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers import MPC
from ocpkit.controllers.mpc_setup import warm_caller
from ocpkit.dynamics import Model, Unicycle
from ocpkit.ocp import OCP, FreeTime, MultipleShooting
from ocpkit.ocp.solvers import auto
from ocpkit.ocp.solvers.auto import Structure, choose, classify
from ocpkit.ocp.solvers.registry import SOLVERS

FATROP_OK = SOLVERS["fatrop"].available()
needs_fatrop = pytest.mark.skipif(not FATROP_OK, reason="fatrop not in this CasADi")
TR = MultipleShooting(N=10, integrator="rk4")


def _unicycle_ocp():
    """Drive to (3, 3) past a disc at (1.5, 1.2) of radius 0.6 m: a nonlinear re-plan."""
    ocp = OCP(Unicycle(), horizon=2.0)
    ocp.minimize(running=lambda x, u: (x["x"] - 3.0) ** 2 + (x["y"] - 3.0) ** 2
                 + 0.1 * u["v"] ** 2 + 0.1 * u["om"] ** 2)
    ocp.subject_to_path(lambda x, u: (x["x"] - 1.5) ** 2 + (x["y"] - 1.2) ** 2 >= 0.36)
    return ocp


X0 = np.array([0.0, 0.0, 0.0])
X1 = np.array([0.1, -0.05, 0.6])  # far from where the first plan put the vehicle at 0.2 s


def _budgeted_warm_replans(mpc):
    """Give `mpc` the pick's own warm instance with a budget of one iteration (a real
    failure of that solver: one step from the shift does not reach feasibility); returns
    the statistics of its calls.
    """
    _, real = warm_caller(mpc.nlp, False, 1, None, False)
    seen = []

    def once(inputs):
        res, stats = real(inputs)
        seen.append(stats)
        return res, stats

    mpc._warm_call = once
    return seen


@pytest.mark.parametrize("structure, cls", [
    (Structure(replans=True, N=20), "re-plans"),
    (Structure(replans=True, free_time=True, N=20), "free time"),
    (Structure(replans=True, dae=True, N=20), "DAE"),
    (Structure(replans=True, N=auto.LARGE_N + 1), "large"),
])
def test_an_mpc_is_classed_by_its_problem_first(structure, cls):
    assert classify(structure) == cls
    want = next(n for n in auto.RULES[cls] if SOLVERS[n].available())
    assert choose(structure).solver is SOLVERS[want]


@needs_fatrop
def test_the_default_mpc_runs_the_replans_pick_with_a_fallback():
    mpc = MPC(_unicycle_ocp(), TR)
    want = next(n for n in auto.RULES["re-plans"] if SOLVERS[n].available())
    assert mpc.nlp.preset is SOLVERS[want]
    assert mpc.solver_choice == f"auto: {auto.REASONS['re-plans']} -> {want}"
    assert mpc.fallback is SOLVERS[auto.FALLBACK]
    assert MPC(_unicycle_ocp(), TR, solver="fatrop").fallback is None  # named: none
    timed = MPC(_unicycle_ocp(), TR, max_time=1.0)  # only IPOPT has a wall-time budget
    assert timed.nlp.preset is SOLVERS["ipopt"] and timed.fallback is None


@needs_fatrop
def test_a_failed_fatrop_replan_is_solved_again_by_ipopt_within_the_step():
    mpc = MPC(_unicycle_ocp(), TR)
    assert mpc.nlp.preset is SOLVERS["fatrop"]
    ref = MPC(_unicycle_ocp(), TR, solver="ipopt")
    np.testing.assert_allclose(mpc(0.0, X0), ref(0.0, X0), atol=1e-6)
    seen = _budgeted_warm_replans(mpc)
    u = mpc(0.2, X1)
    # fatrop ran once, stopped by its budget short of the optimum: a real failure
    assert len(seen) == 1 and not seen[0]["success"]
    assert not mpc.failures and not mpc.limited
    st = mpc.stats[-1]
    assert st.solver == "ipopt" and st.max_violation < 1e-6
    assert st.solver_choice.startswith(mpc.solver_choice + "; fatrop failed (status ")
    assert st.solver_choice.endswith("; fell back to ipopt")
    assert mpc.plan.success and mpc.plan.stats.solver == "ipopt"
    assert mpc.plan.stats.solver_choice == st.solver_choice
    u_ref = ref(0.2, X1)
    assert np.abs(u_ref - u).max() < 1e-6  # IPOPT's optimum, not a shifted old plan
    assert np.abs(u_ref - mpc._last[0][mpc._u0_cols]).max() < 1e-6
    # the next re-plan tries fatrop again (the budget still on: it fails, IPOPT again)
    mpc(0.4, X1 + 0.02)
    assert len(seen) == 2 and mpc.stats[-1].solver == "ipopt" and not mpc.failures


@needs_fatrop
def test_a_named_solver_has_no_fallback_and_a_failed_replan_is_recorded():
    mpc = MPC(_unicycle_ocp(), TR, solver="fatrop")
    mpc(0.0, X0)
    previous = mpc.plan
    seen = _budgeted_warm_replans(mpc)
    u = mpc(0.2, X1)
    assert len(seen) == 1 and len(mpc.failures) == 1
    f = mpc.failures[0]
    assert mpc.nlp.preset.status(seen[0]) == "SOLVER_RET_UNKNOWN"  # fatrop's catch-all
    # named from the iterate: the MPC has no budget of its own, and the iterate is infeasible
    assert f.applied == "shifted plan" and f.status == "Infeasible_Point"
    assert f.message == "fatrop: Infeasible_Point"
    assert mpc.stats[-1].solver == "fatrop" and mpc.stats[-1].solver_choice == "requested"
    np.testing.assert_allclose(u, previous.u[1], atol=1e-12)  # the old plan one step on


@needs_fatrop
def test_a_replan_both_solvers_fail_is_one_failure_naming_both():
    di = Model(states=["p", "v"], controls=["a"], ode=lambda x, u, p: ca.vertcat(x["v"], u["a"]),
               control_bounds={"a": (-1.0, 1.0)})
    ocp = OCP(di, horizon=1.0)
    cap = ocp.parameter("cap", 10.0)
    ocp.minimize(running=lambda x, u: x["p"] ** 2 + 0.1 * u["a"] ** 2)
    ocp.subject_to_path(lambda x, u: x["p"] <= cap)
    mpc = MPC(ocp, MultipleShooting(N=10, integrator="euler"))
    assert mpc.nlp.preset is SOLVERS["fatrop"]
    x = np.array([0.0, 0.0])
    mpc(0.0, x)
    assert not mpc.failures
    mpc.set_parameter("cap", -5.0)  # out of reach within the horizon: infeasible
    mpc(0.1, x)
    assert len(mpc.failures) == 1
    f = mpc.failures[0]
    assert f.applied == "shifted plan"
    assert f.message.startswith("fatrop: ") and "; ipopt: " in f.message
    assert f.status not in SOLVERS["ipopt"].success_statuses
    assert f.message.endswith(f"ipopt: {f.status}")
    assert mpc.stats[-1].solver == "ipopt" and "fell back to ipopt" in mpc.stats[-1].solver_choice


@needs_fatrop
def test_a_pick_that_cannot_take_the_nlp_is_replaced_at_the_build():
    m = Model(states=["p"], controls=["u"], ode=lambda x, u, p: u["u"])
    ocp = OCP(m, horizon=1.0)
    ocp.minimize(running=lambda x, u: u["u"] ** 2 + (x["p"] - 2.0) ** 2)
    # a control row at the last node fatrop's stage structure does not take
    ocp.subject_to_path(lambda x, u: [x["p"] >= 1.0, u["u"] <= 2.0])
    tr = MultipleShooting(N=4, integrator="euler")
    mpc = MPC(ocp, tr)
    assert mpc.nlp.preset is SOLVERS["ipopt"] and mpc.fallback is None
    assert "fatrop cannot take it" in mpc.solver_choice
    assert mpc.solver_choice.endswith("fell back to ipopt")
    ref = MPC(ocp, tr, solver="ipopt")
    x = np.array([1.2])
    np.testing.assert_allclose(mpc(0.0, x), ref(0.0, x), atol=1e-9)
    assert mpc.plan.success and mpc.stats[-1].solver_choice == mpc.solver_choice


def test_a_free_time_mpc_is_picked_as_free_time():
    ocp = OCP(Unicycle(), horizon=FreeTime(guess=3.0, lower=0.5, upper=10.0))
    ocp.final_state(x=1.0, y=1.0)
    ocp.minimize(running=lambda x, u: u["v"] ** 2 + u["om"] ** 2)
    mpc = MPC(ocp, TR, sampling_time=0.1)
    want = next(n for n in auto.RULES["free time"] if SOLVERS[n].available())
    assert mpc.nlp.preset is SOLVERS[want]
    assert mpc.solver_choice.startswith(f"auto: {auto.REASONS['free time']}")


@needs_fatrop
def test_the_fallback_keeps_the_mpcs_iteration_budget():
    mpc = MPC(_unicycle_ocp(), TR, max_iter=1)
    assert mpc.nlp.preset is SOLVERS["fatrop"] and mpc.fallback is SOLVERS["ipopt"]
    mpc(0.0, X0)  # cold: the solvers' own limits
    for k, x in enumerate((X1, X1 + 0.05, X1 + 0.1), start=1):
        mpc(0.2 * k, x)
    fell = [s for s in list(mpc.stats)[1:] if s.solver == "ipopt"]
    assert fell and all(s.solver_choice.endswith("fell back to ipopt") for s in fell)
    assert all(s.iterations <= 1 for s in fell)  # IPOPT held to the same one iteration
    for f in mpc.failures:  # both stopped by the budget short of feasibility
        assert f.message.startswith("fatrop: ") and "; ipopt: " in f.message
        assert f.status in SOLVERS["ipopt"].limit_statuses


@needs_fatrop
def test_fatrop_stopped_by_the_budget_at_a_feasible_iterate_is_applied():
    """fatrop reports its iteration limit as the catch-all SOLVER_RET_UNKNOWN: at the MPC's
    budget it counts as the budget's, so a feasible iterate is applied as for IPOPT.
    """
    from ocpkit.dynamics import DoubleIntegrator

    di = DoubleIntegrator(a_max=1e3)  # linear dynamics, bounds far: one step is feasible
    ocp = OCP(di, horizon=1.0)
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + x["y"] ** 2 + 0.1 * u["ax"] ** 2
                 + 0.1 * u["ay"] ** 2)
    mpc = MPC(ocp, MultipleShooting(N=10, integrator="euler"), solver="fatrop", max_iter=1)
    x = np.array([1.0, -0.5, 0.3, 0.8])
    mpc(0.0, x)
    for k in range(1, 4):
        mpc(0.1 * k, x * (1 - 0.1 * k))
    assert not mpc.failures and len(mpc.limited) == 3
    assert all(s.max_violation <= 1e-6 for s in list(mpc.stats)[1:])
