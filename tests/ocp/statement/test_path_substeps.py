"""``subject_to_path(f, at="substeps")``: path constraints between the nodes.

rockit's bang-bang chain (p''' = jerk, |v| <= 1, |a| <= 5, p from 0 to 2 at rest, minimum
time): with the constraint at the nodes only the plan overshoots |v| = 1 between them; at
the substeps of MS-RK4 it keeps |v| <= 1 + 1e-3 on a fine grid. The NLP is checked against a
plain `casadi.Opti` script of RK4 multiple shooting with the rows at the substep states.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting, SingleShooting
from ocpkit.ocp.solution.verdict import verdict

CHAIN = Model(states=["p", "v", "a"], controls=["j"],
              ode=lambda x, u, p: [x["v"], x["a"], u["j"]], name="chain")


def chain_ocp(at: str) -> OCP:
    ocp = OCP(CHAIN, FreeTime(3.0, 0.1, 10.0))
    ocp.initial_state([0.0, 0.0, 0.0])
    ocp.final_state([2.0, 0.0, 0.0])
    ocp.bound_state("a", -5.0, 5.0)
    ocp.subject_to_path(lambda x, u: x["v"] ** 2 <= 1, at=at)
    ocp.minimize(terminal=lambda xf, tf: tf)
    return ocp


def test_substeps_on_fatrop_reach_ipopts_optimum():
    tr = MultipleShooting(N=10, integrator="rk4", substeps=4)
    a = chain_ocp("substeps").solve(tr, "fatrop")
    b = chain_ocp("substeps").solve(tr, "ipopt")
    assert a.success and a.tf == pytest.approx(b.tf, abs=1e-7)


def test_substeps_keep_the_bound_between_the_nodes():
    fine = lambda sol: np.abs(sol.x_at(np.linspace(0.0, sol.tf, 2001))[:, 1]).max()  # noqa: E731
    tr = MultipleShooting(N=20, integrator="rk4", substeps=8)
    at_nodes = chain_ocp("nodes").solve(tr)
    ocp = chain_ocp("substeps")
    labels = ocp.build(tr).maps.row_labels
    assert sum("substep" in label for label in labels) == 20 * 7  # N (substeps - 1) rows
    between = ocp.solve(tr)
    assert at_nodes.success and between.success
    assert fine(at_nodes) > 1.03  # the overshoot the issue reported
    assert fine(between) <= 1.0 + 1e-3
    assert verdict(between).path_violation < 0.1 * verdict(at_nodes).path_violation


def opti_chain(N: int, S: int) -> float:
    opti = ca.Opti()
    T = opti.variable()
    X, U = opti.variable(3, N + 1), opti.variable(1, N)
    h = T / N / S
    f = lambda x, u: ca.vertcat(x[1], x[2], u)  # noqa: E731
    for k in range(N):
        x = X[:, k]
        for j in range(S):
            k1 = f(x, U[k])
            k2 = f(x + h / 2 * k1, U[k])
            k3 = f(x + h / 2 * k2, U[k])
            k4 = f(x + h * k3, U[k])
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if j < S - 1:
                opti.subject_to(x[1] ** 2 <= 1)
        opti.subject_to(X[:, k + 1] == x)
    for k in range(N + 1):
        opti.subject_to(X[1, k] ** 2 <= 1)
    opti.subject_to(opti.bounded(-5, X[2, :], 5))
    opti.subject_to(X[:, 0] == 0)
    opti.subject_to(X[:, N] == ca.vertcat(2, 0, 0))
    opti.subject_to(opti.bounded(0.1, T, 10.0))
    opti.set_initial(T, 3.0)
    opti.set_initial(X, np.linspace([0, 0, 0], [2, 0, 0], N + 1).T)
    opti.minimize(T)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-12, "sb": "yes"})
    return float(opti.solve().value(T))


@pytest.mark.parametrize("make", [lambda: MultipleShooting(N=8, integrator="rk4", substeps=3),
                                  lambda: SingleShooting(N=8, substeps=3)], ids=["ms", "ss"])
def test_substep_rows_match_an_opti_script(make):
    sol = chain_ocp("substeps").solve(make(), "ipopt", {"tol": 1e-12})
    assert sol.success
    assert sol.tf == pytest.approx(opti_chain(8, 3), abs=1e-8)


def test_substeps_with_a_shaped_control():
    tr = MultipleShooting(N=20, integrator="rk4", substeps=8, controls="linear")
    sol = chain_ocp("substeps").solve(tr)
    assert sol.success
    at_substeps = np.linspace(0.0, sol.tf, 20 * 8 + 1)  # x_at follows the shaped control
    assert np.abs(sol.x_at(at_substeps)[:, 1]).max() <= 1.0 + 1e-7
    # the jerk is unbounded (|j| ~ 380 here): between the substeps RK4's own error shows
    assert np.abs(sol.x_at(np.linspace(0.0, sol.tf, 2001))[:, 1]).max() <= 1.0 + 5e-3


def test_collocation_holds_substeps_at_its_points():
    a = chain_ocp("substeps").solve(DirectCollocation(N=10))
    b = chain_ocp("nodes").solve(DirectCollocation(N=10))  # points: the default already
    assert a.success and a.tf == pytest.approx(b.tf, abs=1e-9)


@pytest.mark.parametrize("make, match", [
    (lambda: MultipleShooting(N=5, integrator="rk4"), "substeps >= 2"),
    (lambda: SingleShooting(N=5, substeps=1), "substeps >= 2"),
    (lambda: MultipleShooting(N=5, integrator="cvodes"), "fixed-step integrator"),
    (lambda: DirectCollocation(N=5, path_at="nodes"), "path_at='nodes'"),
], ids=["ms-one-substep", "ss-one-substep", "cvodes", "dc-nodes"])
def test_substeps_where_there_are_none(make, match):
    with pytest.raises(OCPDefinitionError, match=r"`at='substeps'`.*" + match.replace("(", r"\(")):
        chain_ocp("substeps").build(make())


@pytest.mark.parametrize("at", ["points", "everywhere", 3])
def test_bad_at(at):
    ocp = chain_ocp("nodes")
    with pytest.raises(OCPDefinitionError, match="`at` must be 'nodes' or 'substeps'"):
        ocp.subject_to_path(lambda x, u: x["v"] <= 1, at=at)
