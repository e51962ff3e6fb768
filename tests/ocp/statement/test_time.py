"""`ocp.t`: the time at each node, collocation point and integrator stage (issue 12, item 2).

Tracking ``sin(t)`` with a single integrator, with a path constraint that grows with time,
against plain `casadi.Opti` scripts of the same discretization (to 1e-8), for a fixed and
a free final time.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, FreeTime, MultipleShooting

from . import _opti
from .conftest import TIGHT, combos

N = 12


def _model():
    return Model(["pos"], ["force"], lambda x, u, p: [u["force"]], name="integrator")


def _ocp(horizon, path=True):
    ocp = OCP(_model(), horizon=horizon)
    ocp.initial_state([0.0])
    t = ocp.t
    ocp.minimize(running=lambda x, u: (x["pos"] - ca.sin(t)) ** 2 + 0.1 * u["force"] ** 2
                 + (0.2 if isinstance(horizon, FreeTime) else 0.0))
    if path:
        ocp.subject_to_path(lambda x, u: x["pos"] <= 0.6 + 0.1 * t)
    return ocp


def _reference(method, tf, path=True, **kw):
    return _opti.solve(lambda x, u, v: u, lambda x, u, t, v: (x - ca.sin(t)) ** 2 + 0.1 * u ** 2
                       + (0.2 if tf is None else 0.0), 1, 1, N, method, tf, x0=[0.0],
                       path=(lambda x, u, t, v: [x <= 0.6 + 0.1 * t]) if path else None, **kw)


@combos()
def test_tracking_sin_fixed_time_equals_opti(make, method, solver):
    sol = _ocp(3.0).solve(make(N), solver, TIGHT[solver])
    assert sol.success, sol.message
    ref = _reference(method, 3.0)
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.cost == pytest.approx(ref["cost"], rel=tol, abs=tol)
    np.testing.assert_allclose(sol.x[:, 0], ref["X"][0], atol=10 * tol)
    assert sol.x[:, 0].max() > 0.6  # the time-varying bound is what holds it


@combos()
def test_tracking_sin_free_time_equals_opti(make, method, solver):
    ocp = _ocp(FreeTime(guess=2.0, lower=0.3, upper=6.0), path=False)
    ocp.final_state([1.2])
    sol = ocp.solve(make(N), solver, TIGHT[solver])
    assert sol.success, sol.message
    ref = _reference(method, None, path=False, xf={0: 1.2}, tf_bounds=(0.3, 6.0), tf_guess=2.0)
    assert 0.31 < ref["tf"] < 5.9  # an interior optimum: the time is what sets it
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.tf == pytest.approx(ref["tf"], rel=10 * tol)
    assert sol.cost == pytest.approx(ref["cost"], rel=tol, abs=tol)
    np.testing.assert_allclose(sol.x[:, 0], ref["X"][0], atol=10 * tol)


def test_time_in_the_terminal_cost_says_use_tf():
    ocp = _ocp(3.0)
    with pytest.raises(OCPDefinitionError, match="`ocp.t`.*`tf`"):  # refused where stated
        ocp.minimize(running=lambda x, u: u["force"] ** 2,
                     terminal=lambda xf, tf: ocp.t * xf["pos"])


def test_time_in_a_final_constraint_says_use_tf():
    ocp = _ocp(3.0)
    with pytest.raises(OCPDefinitionError, match="`ocp.t`.*`tf`"):  # refused where stated
        ocp.subject_to_final(lambda xf, tf: xf["pos"] <= ocp.t)


def test_a_problem_without_time_builds_no_time():
    ocp = OCP(_model(), horizon=1.0)
    ocp.initial_state([0.0])
    ocp.minimize(running=lambda x, u: u["force"] ** 2 + x["pos"] ** 2)
    assert not ocp._spec().uses_time


def test_resimulation_checks_a_time_varying_path_constraint_at_its_own_times():
    sol = _ocp(3.0).solve(MultipleShooting(N=30, integrator="rk4"))
    assert sol.success
    viol = sol.resimulate("rk4").max_path_violation
    # read at t = 0 the bound would be 0.6, which the plan exceeds by more than 0.15
    assert viol is not None and viol < 0.02
    assert sol.x[:, 0].max() > 0.6 + 0.15


def test_declarations_rebuild_and_numbers_do_not():
    ocp = _ocp(3.0)
    tr = MultipleShooting(N=6, integrator="euler")
    ocp.solve(tr)
    n = ocp.n_builds
    ocp.variable("w", guess=0.0)
    ocp.solve(tr)
    assert ocp.n_builds == n + 1
    ocp.parameter("gain", 1.0)
    ocp.solve(tr)
    ocp.set_parameter("gain", 2.0)
    sol = ocp.solve(tr)
    assert ocp.n_builds == n + 2 and sol.stats.build_time == 0
