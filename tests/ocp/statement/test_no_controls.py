"""Models with no controls: design variables, initial states and durations are the freedom.

References: the dymos Hull problem (closed form), a projectile's range ``v0^2 / g`` (RK4
and Radau collocation integrate a quadratic exactly), and a plain `casadi.Opti` script of
the same Euler / RK4 / Radau discretization for a nonlinear decay.
"""

import numpy as np
import pytest

from ocpkit.controllers import LQR, MPC
from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import (
    OCP,
    DirectCollocation,
    FreeTime,
    MultipleShooting,
    SingleShooting,
    Trajectory,
)

from . import _opti
from .conftest import TIGHT, combos

X0, TF, C = 1.5, 5.0, 5.0
HULL_XF = X0 - C * X0 * TF / (1 + C * TF)  # dymos' closed form
G, V0 = 9.81, 10.0


def hull_ocp() -> tuple[OCP, object]:
    model = Model(states=["x"], controls=[], ode=lambda x, u, p: [p["u"]],
                  params={"u": 0.0}, name="hull")
    ocp = OCP(model, TF)
    ocp.initial_state([X0])
    u = ocp.variable("u")  # the model's parameter, optimized
    ocp.minimize(running=lambda x, _u: u ** 2 / 2, terminal=lambda xf, tf: C * xf["x"] ** 2 / 2)
    return ocp, u


@combos()
def test_hull_problem_matches_the_closed_form(make, method, solver):
    ocp, _ = hull_ocp()
    sol = ocp.solve(make(8), solver, TIGHT[solver])
    assert sol.success
    assert sol.u.shape == (8, 0)
    u_ref = -C * X0 / (1 + C * TF)
    assert sol.x[-1, 0] == pytest.approx(HULL_XF, abs=1e-8)
    assert sol.variables["u"][0] == pytest.approx(u_ref, abs=1e-8)
    assert sol.cost == pytest.approx(C * HULL_XF ** 2 / 2 + u_ref ** 2 * TF / 2, abs=1e-8)


def projectile() -> Model:
    return Model(states=["x", "y", "vx", "vy"], controls=[],
                 ode=lambda x, u, p: [x["vx"], x["vy"], 0 * x["x"], -p["g"]],
                 params={"g": G}, name="projectile")


def launch(ocp: OCP) -> None:
    ocp.initial_state(x=0.0, y=0.0)
    ocp.subject_to_boundary(lambda x0, xf, tf: x0["vx"] ** 2 + x0["vy"] ** 2 == V0 ** 2)


@pytest.mark.parametrize("make", [lambda: MultipleShooting(N=6, integrator="rk4"),
                                  lambda: DirectCollocation(N=6)], ids=["ms-rk4", "dc"])
@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_projectile_range_is_v0_squared_over_g(make, solver):
    ocp = OCP(projectile(), FreeTime(1.0, 0.1, 10.0))
    launch(ocp)
    ocp.final_state(y=0.0)
    ocp.minimize(terminal=lambda xf, tf: -xf["x"])
    sol = ocp.solve(make(), solver, TIGHT[solver],
                    guess={"x": np.array([5.0, 1.0, 7.0, 0.0]), "tf": 1.4})
    assert sol.success
    assert sol.x[-1, 0] == pytest.approx(V0 ** 2 / G, abs=1e-8)
    assert sol.tf == pytest.approx(np.sqrt(2) * V0 / G, abs=1e-7)  # launched at 45 degrees
    assert sol.x[0, 2] == pytest.approx(V0 / np.sqrt(2), abs=1e-6)


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_two_phase_ballistic_trajectory(solver):
    """Up to the apex, then down to the ground: the durations are the only freedom."""
    up = OCP(projectile(), FreeTime(0.7, 0.05, 5.0))
    launch(up)
    up.final_state(vy=0.0)
    down = OCP(projectile(), FreeTime(0.7, 0.05, 5.0))
    down.final_state(y=0.0)
    down.minimize(terminal=lambda xf, tf: -xf["x"])
    guess = [{"x": np.array([2.5, 2.0, 7.0, 3.0]), "tf": 0.7},
             {"x": np.array([7.5, 2.0, 7.0, -3.0]), "tf": 0.7}]
    tsol = Trajectory([up, down]).solve(MultipleShooting(N=5, integrator="rk4"), solver,
                                        TIGHT[solver], guess=guess)
    assert tsol.success
    assert tsol.phases[1].x[-1, 0] == pytest.approx(V0 ** 2 / G, abs=1e-8)
    apex = V0 / np.sqrt(2) / G
    assert tsol.start_times[1] == pytest.approx(apex, abs=1e-7)
    assert tsol.tf == pytest.approx(2 * apex, abs=1e-7)


def decay_ocp() -> OCP:
    model = Model(states=["x"], controls=[], ode=lambda x, u, p: [-p["k"] * x["x"]],
                  params={"k": 1.0}, name="decay")
    ocp = OCP(model, 2.0)
    ocp.initial_state([1.0])
    k = ocp.variable("k", guess=1.0)  # sqpmethod needs a start near 0.7
    ocp.minimize(running=lambda x, _u: 0.1 * k ** 2 + x["x"] ** 2,
                 terminal=lambda xf, tf: 10 * (xf["x"] - 0.3) ** 2)
    return ocp


@combos()
def test_design_parameter_problem_matches_an_opti_script(make, method, solver):
    N = 6
    sol = decay_ocp().solve(make(N), solver, TIGHT[solver])
    ref = _opti.solve(lambda x, u, v: -v[0] * x, lambda x, u, t, v: 0.1 * v[0] ** 2 + x ** 2,
                      1, 0, N, method, 2.0, x0=[1.0], variables=[(1, 1.0, -np.inf, np.inf)],
                      terminal=lambda xf, tf, E, v: 10 * (xf - 0.3) ** 2)
    assert sol.success
    assert sol.cost == pytest.approx(ref["cost"], abs=1e-8)
    assert sol.variables["k"][0] == pytest.approx(ref["V"][0][0], abs=1e-7)
    np.testing.assert_allclose(sol.x[:, 0], ref["X"][0], atol=1e-8)


def test_single_shooting_and_sampling_without_controls():
    ocp, _ = hull_ocp()
    sol = ocp.solve(SingleShooting(N=4))
    assert sol.u_at(np.array([0.0, 2.5])).shape == (2, 0)
    np.testing.assert_allclose(sol.x_at(np.array([0.0, TF]))[:, 0], [X0, HULL_XF], atol=1e-8)


def test_controllers_refuse_a_model_with_no_controls():
    ocp, _ = hull_ocp()
    with pytest.raises(OCPDefinitionError, match="`ocp`.*no controls"):
        MPC(ocp, MultipleShooting(N=5))
    with pytest.raises(OCPDefinitionError, match="`model`.*no controls"):
        LQR(ocp.model, [0.0], [], np.eye(1), np.zeros((0, 0)))
