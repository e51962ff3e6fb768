"""Collocation path constraints hold where the controls live (issue 12, item 1).

A double integrator from rest at 0 to rest at 0.5 in 2 s, minimizing the control effort,
with the mixed state-control constraint ``u + 0.5 v <= 0.6`` (active near the start, where
the unconstrained optimum ``u = 0.75 (1 - t)`` exceeds it).
"""

import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation

LIMIT = 0.6


def _ocp() -> OCP:
    model = Model(["pos", "vel"], ["u"], lambda x, u, p: [x["vel"], u["u"]], name="dint")
    ocp = OCP(model, horizon=2.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([0.5, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    ocp.subject_to_path(lambda x, u: u["u"] + 0.5 * x["vel"] <= LIMIT)
    return ocp


def _point_values(sol, nlp):
    """``u + 0.5 v`` at every collocation point, from the solver's variables."""
    vel = []
    for start, n, label, node, kind in nlp.maps.var_labels:
        if label == "collocation state":
            vel.append(sol._w[start + 1])
    roots, u = sol.u_points  # (d,), (N, d, nu)
    return u[:, :, 0].ravel() + 0.5 * np.array(vel)


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_mixed_constraint_holds_at_the_collocation_points(scheme):
    ocp = _ocp()
    tr = DirectCollocation(N=10, degree=3, scheme=scheme)
    sol = ocp.solve(tr)
    assert sol.success
    g = _point_values(sol, ocp.build(tr))
    assert g.max() <= LIMIT + 1e-6
    assert g.max() >= LIMIT - 1e-6  # active: the constraint matters
    assert np.isfinite(sol.cost)


def test_nodes_only_is_kept_as_an_option_and_is_violated_between_nodes():
    ocp = _ocp()
    tr = DirectCollocation(N=10, degree=3, path_at="nodes")
    sol = ocp.solve(tr)
    assert sol.success
    g = _point_values(sol, ocp.build(tr))
    assert g.max() > LIMIT + 1e-3  # the old default: violated at the points
    assert sol.cost < ocp.solve(DirectCollocation(N=10, degree=3)).cost


def test_old_flag_means_nodes_and_points():
    tr = DirectCollocation(N=4, path_at_collocation=True)
    assert tr.path_at == "nodes+points"
    with pytest.raises(OCPDefinitionError, match="`path_at`"):
        DirectCollocation(N=4, path_at="everywhere")


def test_rows_per_placement():
    ocp = _ocp()
    n = {p: ocp.build(DirectCollocation(N=10, degree=3, path_at=p)).maps.ng
         for p in ("points", "nodes", "nodes+points")}
    base = n["nodes"] - 11  # 11 node rows
    assert n["points"] == base + 30  # every point
    assert n["nodes+points"] == base + 30 + 11
