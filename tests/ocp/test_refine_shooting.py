"""Shooting refinement that stays cheap (issue 24): the integration error raises the
integrator's order, only the controls' error splits intervals; a time budget ends it with
``mesh_tolerance_not_met``; long runs print their rounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import DirectCollocation, MultipleShooting, Refinement
from ocpkit.ocp.refine import NOT_MET, refine_shooting, shooting_errors
from tests._cartpole import swing_up

from .test_sampling import lq_ocp, pendulum_ocp

LQ_OPTIMUM = math.tanh(1.0)
TIGHT = {"tol": 1e-12}


def test_the_two_error_parts_of_a_shooting_plan():
    sol = pendulum_ocp().solve(MultipleShooting(N=10, integrator="euler"))
    integration, controls = shooting_errors(sol, 8)
    assert integration.shape == controls.shape == (10,)
    # Euler's own error is the larger part; RK4 on the same mesh cuts it, not the controls'.
    rk4 = pendulum_ocp().solve(MultipleShooting(N=10))
    i4, c4 = shooting_errors(rk4, 8)
    assert i4.max() < 1e-2 * integration.max()
    assert c4.max() == pytest.approx(controls.max(), rel=0.5)


def test_refine_shooting_raises_the_order_before_it_splits():
    tr = MultipleShooting(N=4, integrator="euler")
    small = np.full(4, 1e-9)
    nxt = refine_shooting(tr, np.full(4, 1e-3), small, 1e-6, 1e-3, 4)
    assert (nxt.N, nxt.integrator, nxt.substeps) == (4, "rk4", 1)  # no new intervals
    # RK4 error 1e-3 at tol 1e-6: (1e3)^(1/4) = 5.6 -> 6 substeps, the mesh unchanged
    more = refine_shooting(nxt, np.full(4, 1e-3), small, 1e-6, 1e-3, 4)
    assert (more.N, more.substeps) == (4, 6)
    # Controls over their tolerance in interval 2 only: that interval alone splits, by
    # ceil(sqrt(e / control_tol)) = 3; its integration error falls by 3^4, enough here.
    split = refine_shooting(more, np.array([0, 0, 5e-5, 0.0]), np.array([0, 0, 9e-3, 0]),
                            1e-6, 1e-3, 4)
    assert split.N == 6 and split.substeps == 6
    np.testing.assert_allclose(split.mesh, [0.25, 0.25, 0.25 / 3, 0.25 / 3, 0.25 / 3, 0.25])


def test_order_refinement_on_lq_splits_for_the_controls_only():
    tol = 1e-6
    sol = lq_ocp().solve(MultipleShooting(N=4), solver_options=TIGHT, refine=tol)
    history = sol.stats.mesh_history
    assert sol.success and sol.status == "Solve_Succeeded"
    last = history[-1]
    assert last["max_error"] <= tol and last["control_error"] <= math.sqrt(tol)
    assert all(h["control_error"] > math.sqrt(tol) for h in history[:-1])
    # x' = u: RK4 integrates the plan exactly, so no round raises the substeps.
    assert {h["substeps"] for h in history} == {1} and {h["integrator"] for h in history} == {"rk4"}
    # The controls' error bounds how far the piecewise-constant plan is from the continuous
    # optimum: the cost's relative error is of its size (measured 1.0e-3 at 1e-3), not tol.
    first = abs(history[0]["cost"] - LQ_OPTIMUM) / LQ_OPTIMUM
    error = abs(sol.cost - LQ_OPTIMUM) / LQ_OPTIMUM
    assert error <= 2 * math.sqrt(tol) < first
    assert "(rk4, 1 substep(s); controls" in sol.message


def test_an_euler_start_becomes_rk4():
    sol = pendulum_ocp().solve(MultipleShooting(N=20, integrator="euler"), refine=1e-5)
    history = sol.stats.mesh_history
    assert sol.success and history[0]["integrator"] == "euler"
    assert history[1]["integrator"] == "rk4" and history[1]["N"] >= history[0]["N"]
    assert history[-1]["max_error"] <= 1e-5


def test_a_time_budget_ends_with_tolerance_not_met():
    sol = pendulum_ocp().solve(MultipleShooting(N=10),
                               refine=Refinement(1e-10, max_time=1e-3))
    assert not sol.success and sol.status == NOT_MET
    assert len(sol.stats.mesh_history) == 1
    assert "past `max_time` = 0.001 s, at N = 10" in sol.message


def test_progress_lines_name_round_mesh_and_error(capsys):
    pendulum_ocp().solve(MultipleShooting(N=10), refine=Refinement(1e-5, progress=True))
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("ocpkit refine: round 1, N = 10 (rk4, 1 substep(s)), error ")
    assert all(f"round {k}," in line for k, line in enumerate(lines, start=1))
    pendulum_ocp().solve(MultipleShooting(N=10), refine=Refinement(1e-5))  # short: quiet
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("kwargs, match", [
    ({"shooting": "hp"}, "`shooting` must be one of 'order', 'split', got 'hp'"),
    ({"control_tol": 0.0}, "`control_tol` must be finite and > 0"),
    ({"max_time": "1"}, "`max_time` must be a number"),
    ({"progress": 1}, "`progress` must be True, False or None"),
])
def test_shooting_settings_are_checked(kwargs, match):
    with pytest.raises(OCPDefinitionError, match=match):
        Refinement(1e-6, **kwargs)


@pytest.mark.slow
def test_swing_up_shooting_needs_few_more_intervals_than_collocation():
    shoot = swing_up().solve(MultipleShooting(N=20), refine=1e-6)
    dc = swing_up().solve(DirectCollocation(N=20), refine=1e-6)
    assert shoot.success and dc.success
    assert shoot.N <= 3 * dc.N  # measured 84 against 72 (split-only: thousands)
    assert shoot.verdict.accurate and shoot.verdict.final_error < 1e-4
