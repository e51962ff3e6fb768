"""`subject_to_boundary`: relations between the initial and the final state (issue 12, item 4).

A periodic orbit: a damped oscillator driven to track ``cos t`` over one period, its
initial state free but equal to its final state, and the initial velocity at least 0.1.
Against plain `casadi.Opti` scripts of the same discretization (to 1e-8).
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, MultipleShooting

from . import _opti
from .conftest import TIGHT, combos

N = 16
TF = 2 * np.pi


def _model():
    return Model(["pos", "vel"], ["F"],
                 lambda x, u, p: [x["vel"], -x["pos"] - 0.2 * x["vel"] + u["F"]], name="osc")


def _ocp():
    ocp = OCP(_model(), horizon=TF)
    t = ocp.t
    ocp.minimize(running=lambda x, u: (x["pos"] - ca.cos(t)) ** 2 + 0.1 * u["F"] ** 2)
    ocp.subject_to_boundary(lambda x0, xf, tf: [x0["pos"] == xf["pos"], x0["vel"] == xf["vel"],
                                                x0["vel"] >= 0.1])
    return ocp


@combos()
def test_periodic_orbit_equals_opti(make, method, solver):
    sol = _ocp().solve(make(N), solver, TIGHT[solver])
    assert sol.success, sol.message
    ref = _opti.solve(lambda x, u, v: ca.vertcat(x[1], -x[0] - 0.2 * x[1] + u),
                      lambda x, u, t, v: (x[0] - ca.cos(t)) ** 2 + 0.1 * u ** 2, 2, 1, N, method,
                      TF, final=lambda xf, tf, x0, E, v: [x0 == xf, x0[1] >= 0.1])
    tol = 1e-8 if solver != "fatrop" else 1e-7
    assert sol.cost == pytest.approx(ref["cost"], rel=tol, abs=tol)
    np.testing.assert_allclose(sol.x.T, ref["X"], atol=10 * tol)
    np.testing.assert_allclose(sol.x[0], sol.x[-1], atol=1e-8)
    assert sol.x[0, 1] == pytest.approx(0.1, abs=1e-7)  # the inequality is active


def test_boundary_rows_are_labelled():
    nlp = _ocp().build(MultipleShooting(N=4, integrator="euler"))
    assert [r for r in nlp.maps.row_labels if r.startswith("boundary")] == [
        "boundary constraint 0", "boundary constraint 1", "boundary constraint 2"]


def test_a_boundary_on_fatrop_keeps_stage_wise_rows():
    # every row reads variables of one stage or two adjacent ones: x0 is carried
    nlp = _ocp().build(MultipleShooting(N=4, integrator="euler"), "fatrop")
    labels = [lab for _, _, lab, _, _ in nlp.maps.var_labels]
    assert labels.count("initial state copy") == 5
    sp = ca.jacobian(nlp.g, nlp.w).sparsity()
    stage_of = np.concatenate([[node] * n for _, n, _, node, _ in nlp.maps.var_labels])
    rows, cols = np.array(sp.get_triplet()[0]), np.array(sp.get_triplet()[1])
    for r in np.unique(rows):
        stages = stage_of[cols[rows == r]]
        assert stages.max() - stages.min() <= 1, nlp.maps.row_labels[r]


def test_boundary_needs_a_relation():
    ocp = OCP(_model(), horizon=1.0)
    with pytest.raises(OCPDefinitionError, match="boundary constraint 0 must return a relation"):
        ocp.subject_to_boundary(lambda x0, xf, tf: x0["pos"] - xf["pos"])
    with pytest.raises(OCPDefinitionError, match="`constraint` must be a function"):
        ocp.subject_to_boundary(3.0)
