"""`ParametricTime`: a fixed horizon that is a parameter, changed without a rebuild.

References: a plain `casadi.Opti` script of the same discretization with the horizon as a
number, the fixed-horizon OCP, and the minimum-energy double integrator's closed form
(cost ``12 / T^3`` for x from 0 to 1 at rest, exact under Radau collocation).
"""

import math

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers import MPC
from ocpkit.dynamics import Model
from ocpkit.errors import DimensionError, OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, ParametricTime, Trajectory

from . import _opti
from .conftest import TIGHT, combos

DI = Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]], name="di")


def di_ocp(horizon, weight: float = 0.01) -> OCP:
    ocp = OCP(DI, horizon)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2 + weight * ocp.t * x["x"] ** 2)
    return ocp


@combos()
def test_set_parameter_solves_the_new_horizon_without_a_rebuild(make, method, solver):
    N = 6
    ocp = di_ocp(ParametricTime("T", 2.0))
    first = ocp.solve(make(N), solver, TIGHT[solver])
    ocp.set_parameter("T", 3.0)
    sol = ocp.solve(make(N), solver, TIGHT[solver])
    assert first.success and sol.success
    assert ocp.n_builds == 1 and sol.stats.build_time == 0
    assert first.tf == 2.0 and sol.tf == 3.0
    assert sol.t[-1] == pytest.approx(3.0, abs=1e-12)
    ref = _opti.solve(lambda x, u, v: ca.vertcat(x[1], u[0]),
                      lambda x, u, t, v: u[0] ** 2 + 0.01 * t * x[0] ** 2,
                      2, 1, N, method, 3.0, x0=[0.0, 0.0], xf={0: 1.0, 1: 0.0})
    assert sol.cost == pytest.approx(ref["cost"], abs=1e-8)
    np.testing.assert_allclose(sol.x.T, ref["X"], atol=1e-7)
    fixed = di_ocp(3.0).solve(make(N), solver, TIGHT[solver])
    assert sol.cost == pytest.approx(fixed.cost, abs=1e-9)


@pytest.mark.parametrize("T", [1.0, 2.0, 4.0])
def test_minimum_energy_cost_follows_the_closed_form(T):
    ocp = di_ocp(ParametricTime("T", 1.0), weight=0.0)
    ocp.set_parameter("T", T)
    sol = ocp.solve(DirectCollocation(N=4))
    assert sol.cost == pytest.approx(12.0 / T ** 3, rel=1e-9)
    assert sol.x_at(np.array([T / 2]))[0, 0] == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_a_parametric_phase_moves_the_later_phases(solver):
    def trajectory(horizon):
        a = OCP(DI, horizon)
        a.initial_state([0.0, 0.0])
        a.final_state(x=0.5)
        a.minimize(running=lambda x, u: u["u"] ** 2)
        b = OCP(DI, 1.0)
        b.final_state([1.0, 0.0])
        b.minimize(running=lambda x, u: u["u"] ** 2 + 0.1 * b.t * x["v"] ** 2)  # reads t0
        return Trajectory([a, b]), a

    traj, first = trajectory(ParametricTime("T1", 1.0))
    traj.solve(MultipleShooting(N=6), solver)
    first.set_parameter("T1", 1.5)
    sol = traj.solve(MultipleShooting(N=6), solver)
    ref = trajectory(1.5)[0].solve(MultipleShooting(N=6), solver)
    assert sol.success and sol.stats.build_time == 0
    np.testing.assert_allclose(sol.start_times, [0.0, 1.5])
    assert sol.cost == pytest.approx(ref.cost, abs=1e-9)


def test_mpc_with_a_time_to_go_horizon():
    ocp = di_ocp(ParametricTime("T", 2.0), weight=0.0)
    mpc = MPC(ocp, MultipleShooting(N=8), sampling_time=0.25)
    mpc(0.0, np.zeros(2))
    ocp.set_parameter("T", 1.75)  # the time left
    u = mpc(0.25, np.array([0.1, 0.3]))
    ref = di_ocp(1.75, weight=0.0)
    ref.initial_state([0.1, 0.3])
    assert u[0] == pytest.approx(ref.solve(MultipleShooting(N=8)).u[0, 0], abs=1e-7)
    assert ocp.n_builds == 1


@pytest.mark.parametrize("make, error, match", [
    (lambda: ParametricTime("T", 0.0), OCPDefinitionError, "`value`"),
    (lambda: ParametricTime("T", -1.0), OCPDefinitionError, "`value`"),
    (lambda: ParametricTime("T", math.nan), OCPDefinitionError, "`value`"),
    (lambda: ParametricTime("T", math.inf), OCPDefinitionError, "`value`"),
    (lambda: ParametricTime("T", "10"), OCPDefinitionError, "`value`"),
    (lambda: ParametricTime("1T", 1.0), OCPDefinitionError, "`name`"),
    (lambda: OCP(DI, ParametricTime("x", 1.0)), OCPDefinitionError, "`name` 'x'.*state"),
    (lambda: OCP(DI, ParametricTime("u", 1.0)), OCPDefinitionError, "`name` 'u'.*control"),
], ids=["zero", "negative", "nan", "inf", "string", "not-identifier", "state", "control"])
def test_bad_parametric_time(make, error, match):
    with pytest.raises(error, match=match):
        make()


@pytest.mark.parametrize("value, error", [(0.0, OCPDefinitionError), (math.nan, DimensionError),
                                          ([1.0, 2.0], DimensionError)])
def test_set_parameter_refuses_a_bad_horizon(value, error):
    ocp = di_ocp(ParametricTime("T", 2.0))
    with pytest.raises(error, match="'T'"):
        ocp.set_parameter("T", value)
    assert ocp.parameters["T"][0] == 2.0
