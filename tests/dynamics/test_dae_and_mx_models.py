"""Rollouts, closed-loop simulation and linearization of DAE and MX models (issue 12, item 8).

A DAE's step solves its algebraic equations (the reduced ODE by Newton's method) and its
linearization eliminates them by the implicit function theorem; an MX model (an ode with
no SX form) runs through the same functions. Each is compared with an SX ODE twin.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers import LQR, simulate
from ocpkit.dynamics import Model, rollout


def _dae():
    # x' = z - x + u, 0 = exp(z) - 1 - x^2: the reduced ODE x' = log(1 + x^2) - x + u
    return Model(["x"], ["u"], lambda x, u, p: [x["z"] - x["x"] + u["u"]], algebraics=["z"],
                 alg=lambda x, u, p: ca.exp(x["z"]) - 1 - x["x"] ** 2,
                 control_bounds={"u": (-5.0, 5.0)}, name="dae")


def _reduced():
    return Model(["x"], ["u"], lambda x, u, p: [ca.log(1 + x["x"] ** 2) - x["x"] + u["u"]],
                 control_bounds={"u": (-5.0, 5.0)}, name="ode")


def _mx_oscillator(mx: bool):
    def ode(x, u, p):
        M = ca.vertcat(ca.horzcat(2 + ca.cos(x["q"]), 0.0), ca.horzcat(0.0, 1.0))
        rhs = ca.vertcat(x["v"], -x["q"] + u["u"])
        if mx:
            return ca.solve(M, rhs, "lapacklu")
        return ca.vertcat(rhs[0] / (2 + ca.cos(x["q"])), rhs[1])
    return Model(["q", "v"], ["u"], ode, control_bounds={"u": (-5.0, 5.0)},
                 name="mx" if mx else "sx")


@pytest.mark.parametrize("pair", [(_dae, _reduced), (lambda: _mx_oscillator(True),
                                                     lambda: _mx_oscillator(False))],
                         ids=["dae", "mx"])
def test_rollout_equals_the_sx_twin(pair):
    model, twin = pair[0](), pair[1]()
    x0 = np.full(model.nx, 0.5)
    u = np.sin(np.linspace(0, 3, 30))[:, None]
    for method in ("euler", "rk4"):
        a = rollout(model, x0, u, 0.05, method=method)
        b = rollout(twin, x0, u, 0.05, method=method)
        np.testing.assert_allclose(a.x, b.x, atol=1e-10)
    # an ensemble with seeded noise: the same draws, the same paths
    a = rollout(model, x0, u, 0.05, n_rollouts=4, noise_std=0.01, seed=3)
    b = rollout(twin, x0, u, 0.05, n_rollouts=4, noise_std=0.01, seed=3)
    np.testing.assert_allclose(a.x, b.x, atol=1e-10)


@pytest.mark.parametrize("pair", [(_dae, _reduced), (lambda: _mx_oscillator(True),
                                                     lambda: _mx_oscillator(False))],
                         ids=["dae", "mx"])
def test_linearize_and_lqr_simulation_equal_the_twin(pair):
    model, twin = pair[0](), pair[1]()
    x0, u0 = np.full(model.nx, 0.3), np.zeros(model.nu)
    for a, b in zip(model.linearize(x0, u0), twin.linearize(x0, u0)):
        np.testing.assert_allclose(a, b, atol=1e-10)
    # the implicit function theorem against finite differences
    A, _ = model.linearize(x0, u0)
    eps = 1e-6
    fd = np.column_stack([(model.ode(x0 + eps * e, u0) - model.ode(x0 - eps * e, u0)) / (2 * eps)
                          for e in np.eye(model.nx)])
    np.testing.assert_allclose(A, fd, atol=1e-7)
    xe, ue = np.zeros(model.nx), np.zeros(model.nu)
    np.testing.assert_allclose(model.ode(xe, ue), 0.0, atol=1e-12)  # an equilibrium
    ctrl = LQR(model, xe, ue, Q=np.eye(model.nx), R=np.eye(model.nu))
    ctrl_twin = LQR(twin, xe, ue, Q=np.eye(model.nx), R=np.eye(model.nu))
    a = simulate(model, ctrl, x0, 0.05, 200)
    b = simulate(twin, ctrl_twin, x0, 0.05, 200)
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    assert np.abs(a.x[-1]).max() < 0.5 * np.abs(x0).max()  # the regulator regulates


def test_gain_scheduled_tracking_of_a_dae_plan_equals_its_twin():
    from ocpkit.controllers import GainScheduledLQR
    from ocpkit.ocp import OCP, DirectCollocation

    def plan(model):
        ocp = OCP(model, horizon=2.0)
        ocp.initial_state([1.0])
        ocp.final_state([0.2])
        ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
        return ocp.solve(DirectCollocation(N=20))

    model, twin = _dae(), _reduced()
    p_dae, p_ode = plan(model), plan(twin)
    assert p_dae.success and p_ode.success
    ctrl = GainScheduledLQR(model, p_dae, Q=np.eye(1), R=np.eye(1))
    ctrl_twin = GainScheduledLQR(twin, p_ode, Q=np.eye(1), R=np.eye(1))
    a = simulate(model, ctrl, [1.1], 0.02, 100)
    b = simulate(twin, ctrl_twin, [1.1], 0.02, 100)
    np.testing.assert_allclose(a.x, b.x, atol=1e-7)
    assert abs(a.x[-1, 0] - 0.2) < 0.05  # tracked to the plan's end from a perturbed start
