"""Every new term on fatrop keeps the NLP stage-wise (issue 12): globals are carried."""

import casadi as ca
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting

from .conftest import assert_stagewise


def _all_terms(dae: bool) -> OCP:
    if dae:
        model = Model(["pos", "vel"], ["F"], lambda x, u, p: [x["vel"], x["acc"]],
                      algebraics=["acc"], alg=lambda x, u, p: x["acc"] + p["k"] * x["pos"] - u["F"],
                      params={"k": 1.0}, name="spring_dae")
    else:
        model = Model(
            ["pos", "vel"], ["F"], lambda x, u, p: [x["vel"], -p["k"] * x["pos"] + u["F"]],
                      params={"k": 1.0}, name="spring")
    ocp = OCP(model, horizon=FreeTime(guess=2.0, lower=0.5, upper=5.0))
    k = ocp.variable("k", guess=1.0, lower=0.1, upper=5.0)
    a = ocp.variable("a", guess=0.0, lower=-1.0, upper=1.0)
    E = ocp.integral(lambda x, u: u["F"] ** 2 + ocp.t)
    ocp.minimize(running=lambda x, u: (x["pos"] - a * ca.sin(ocp.t)) ** 2 + u["F"] ** 2,
                 terminal=lambda xf, tf: E + (k - 1) ** 2)
    ocp.subject_to_path(lambda x, u: x["pos"] <= 1 + 0.1 * ocp.t + a)
    ocp.subject_to_boundary(lambda x0, xf, tf: [x0["pos"] == xf["pos"], x0["vel"] == 0.2])
    ocp.subject_to_final(lambda xf, tf: E <= 10.0)
    return ocp


@pytest.mark.parametrize("dae", [False, True], ids=["ode", "dae"])
@pytest.mark.parametrize("make", [lambda: MultipleShooting(N=8, integrator="euler"),
                                  lambda: MultipleShooting(N=8, integrator="rk4"),
                                  lambda: DirectCollocation(N=8)], ids=["ms-euler", "ms-rk4", "dc"])
def test_every_term_on_fatrop_is_stagewise_and_reaches_ipopts_optimum(make, dae):
    ocp = _all_terms(dae)
    nlp = ocp.build(make(), "fatrop")
    assert_stagewise(nlp)
    ref = ocp.solve(make(), "ipopt")
    sol = ocp.solve(make(), "fatrop")
    assert ref.success and sol.success, (ref.message, sol.message)
    assert sol.cost == pytest.approx(ref.cost, rel=1e-6)
    assert sol.variables["k"][0] == pytest.approx(ref.variables["k"][0], rel=1e-5)
