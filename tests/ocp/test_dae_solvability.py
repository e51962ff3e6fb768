"""A DAE plan is a success only if its algebraic equations have a regular root at every node
(`ocpkit.ocp.solution.dae_check`), not only where the transcription placed algebraic states.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting
from ocpkit.ocp.solution.dae_check import DAE_STATUS, dae_violations


def _sqrt_dae():
    # z**2 = x: a real root only for x >= 0
    return Model(["x"], ["u"], ode=lambda x, u, p: [u["u"]], algebraics=["z"],
                 alg=lambda x, u, p: [x["z"] ** 2 - x["x"]])


def _log_dae():
    # exp(z) = x: a regular root z = log(x) for every x > 0
    return Model(["x"], ["u"], ode=lambda x, u, p: [u["u"]], algebraics=["z"],
                 alg=lambda x, u, p: [np.exp(1.0) ** x["z"] - x["x"]])


def _ocp(x_final, model=None):
    o = OCP(model or _sqrt_dae(), 1.0)
    o.initial_state([1.0])
    o.final_state([x_final])
    o.minimize(running=lambda x, u: u["u"] ** 2)
    return o


def test_a_plan_driven_where_the_algebraic_equation_has_no_root_is_not_success():
    # Euler shooting imposes g = 0 at the start of each interval only: the final node,
    # x = -1, is free of it, and sqpmethod reported success on this plan.
    sol = _ocp(-1.0).solve(MultipleShooting(N=5, integrator="euler"), solver="sqpmethod")
    assert sol.success is False
    assert sol.status == DAE_STATUS
    assert sol.violations[0].name.startswith("algebraic equations have no real root at node 5")
    assert sol.violations[0].amount == pytest.approx(1.0, abs=1e-6)  # |z**2 - x| at z = 0
    assert "not a solution of the DAE" in sol.message


@pytest.mark.parametrize("transcription", [lambda: MultipleShooting(N=5),
                                           lambda: DirectCollocation(N=5)],
                         ids=["ms", "collocation"])
def test_a_solvable_dae_keeps_its_success_and_its_roots(transcription):
    sol = _ocp(2.0, _log_dae()).solve(transcription(), solver="ipopt")
    assert sol.success, sol.message
    assert dae_violations(sol) == []
    np.testing.assert_allclose(sol.x[[0, -1], 0], [1.0, 2.0], atol=1e-8)
    np.testing.assert_allclose(sol.algebraic("z"), np.log(sol.x[:, 0]), atol=1e-8)


def test_an_ode_model_has_no_algebraic_check():
    m = Model(["x"], ["u"], ode=lambda x, u, p: [u["u"]])
    o = OCP(m, 1.0)
    o.initial_state([0.0])
    o.final_state([1.0])
    o.minimize(running=lambda x, u: u["u"] ** 2)
    sol = o.solve(MultipleShooting(N=4))
    assert sol.success and dae_violations(sol) == []
