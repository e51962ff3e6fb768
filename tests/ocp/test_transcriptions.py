"""Every transcription, integrator and solver on the same problems, and analytic optima."""

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench.reference import p3_line_guess
from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError, OptionError
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting, SingleShooting

from .conftest import build_p1, build_p3

# P1, alpha = 1: the right passage of Euler multiple shooting (spec) and of the smooth
# transcriptions (tf -> 14.618 as the mesh is refined).
P1_MS_EULER_TF = 14.6520

COMBOS = [
    (MultipleShooting(N=50, integrator="euler"), "ipopt"),
    (MultipleShooting(N=50, integrator="rk4"), "ipopt"),
    (MultipleShooting(N=50, integrator="rk4", substeps=3), "ipopt"),
    (MultipleShooting(N=50, integrator="cvodes"), "ipopt"),
    (MultipleShooting(N=50, integrator="euler"), "fatrop"),
    (MultipleShooting(N=50, integrator="rk4"), "fatrop"),
    (SingleShooting(N=50, integrator="euler"), "ipopt"),
    (SingleShooting(N=50, integrator="rk4"), "ipopt"),
    (DirectCollocation(N=50, degree=3, scheme="radau"), "ipopt"),
    (DirectCollocation(N=50, degree=3, scheme="legendre"), "ipopt"),
    (DirectCollocation(N=50, degree=1), "ipopt"),
    (DirectCollocation(N=50, degree=5), "ipopt"),
    (DirectCollocation(N=50, degree=3, controls="constant"), "ipopt"),
    (DirectCollocation(N=50, degree=3), "fatrop"),
]


@pytest.fixture(scope="module")
def p1_ms():
    ocp = build_p1(1.0)
    sol = ocp.solve(MultipleShooting(N=50, integrator="euler"))
    assert sol.success and sol.tf == pytest.approx(P1_MS_EULER_TF, rel=1e-4)
    return sol


@pytest.mark.parametrize("transcription, solver", COMBOS, ids=repr)
def test_p1_every_combination_reaches_the_multiple_shooting_optimum(transcription, solver, p1_ms):
    # Single shooting has no state variables to take the default (obstacle-avoiding) state
    # guess; it starts from the multiple-shooting plan's controls instead.
    guess = {"u": p1_ms.u, "tf": p1_ms.tf} if isinstance(transcription, SingleShooting) else None
    sol = build_p1(1.0).solve(transcription, solver=solver, guess=guess)
    assert sol.success, sol.message
    assert sol.tf == pytest.approx(p1_ms.tf, rel=5e-3)
    assert sol.state("x")[sol.N // 2] > sol.state("y")[sol.N // 2]  # the same (right) passage
    assert sol.stats.max_violation < 1e-6
    res = sol.resimulate("cvodes")
    assert sol.stats.resim["node_error"] == res.node_error >= 0.0
    assert res.max_path_violation is not None


@pytest.mark.slow
def test_p1_single_shooting_cvodes(p1_ms):
    sol = build_p1(1.0).solve(SingleShooting(N=50, integrator="cvodes"))
    assert sol.success and sol.tf == pytest.approx(p1_ms.tf, rel=5e-3)


@pytest.mark.parametrize("qpsol", ["qpoases", "osqp"])
@pytest.mark.parametrize("transcription",
                         [MultipleShooting(N=50, integrator="euler"), DirectCollocation(N=20),
                                           SingleShooting(N=30)], ids=repr)
def test_sqpmethod_from_a_converged_neighbour(qpsol, transcription):
    # SQP is a warm-start solver here (PERFORMANCE.md). From IPOPT's optimum, with its
    # multipliers, it confirms optimality in a few iterations ...
    ocp = build_p1(1.0)
    guess = None
    if isinstance(transcription, SingleShooting):
        guess = {"u": ocp.solve(MultipleShooting(N=30, integrator="euler")).u, "tf": 14.65}
    base = ocp.solve(transcription, guess=guess)
    sol = ocp.solve(transcription, solver="sqpmethod", solver_options={"qpsol": qpsol}, guess=base)
    assert sol.success, sol.message
    assert sol.cost == pytest.approx(base.cost, rel=1e-8)
    assert sol.stats.iterations <= 5
    # ... and after a 1 % parameter change it reaches IPOPT's new optimum (with a
    # quasi-Newton Hessian: the regularized exact one converges only linearly here).
    ocp.set_parameter("alpha", 1.01)
    ref = ocp.solve(transcription, guess=base)
    sol = ocp.solve(transcription, solver="sqpmethod", guess=base,
                    solver_options={"qpsol": qpsol, "hessian_approximation": "limited-memory"})
    assert sol.success, sol.message
    assert sol.cost == pytest.approx(ref.cost, rel=1e-6)


@pytest.mark.parametrize(
    "transcription, solver, exception, match",
    [
        (SingleShooting(N=20), "fatrop", OCPDefinitionError, "fatrop needs a stage-wise NLP"),
        (MultipleShooting(N=20, integrator="euler"), "sqpmethod", OptionError,
         "`qpsol` must be one of"),
    ],
    ids=["fatrop-single-shooting", "sqp-unknown-qp"],
)
def test_unsupported_combinations_raise_clear_errors(transcription, solver, exception, match):
    opts = {"qpsol": "cplex"} if solver == "sqpmethod" else None
    with pytest.raises(exception, match=match):
        build_p1().solve(transcription, solver=solver, solver_options=opts)


@pytest.fixture(scope="module")
def p3_two_stage():
    """P3's spec optimum: a guess from collocation with the obstacle enforced between nodes
    (from the spec's straight-line guess), then Euler multiple shooting, N = 50.
    """
    ocp = build_p3()
    dense = ocp.solve(DirectCollocation(N=50, path_at_collocation=True), guess=p3_line_guess())
    sol = ocp.solve(MultipleShooting(N=50, integrator="euler"), guess=dense)
    assert sol.success
    return sol


def test_p3_plan_matches_spec(p3_two_stage):
    sol = p3_two_stage
    assert sol.tf == pytest.approx(8.534734, rel=1e-3)
    assert sol.cost == pytest.approx(11.172333, rel=1e-3)
    d2 = (sol.state("x") - 5) ** 2 + (sol.state("y") - 5) ** 2
    assert np.all(d2 >= 9 - 1e-6)
    assert sol.u.min() >= 11.68 - 1e-2 and sol.u.max() <= 12.98 + 1e-2


P3_COMBOS = [
    (MultipleShooting(N=50, integrator="rk4"), "ipopt"),
    (MultipleShooting(N=50, integrator="euler"), "fatrop"),
    (MultipleShooting(N=50, integrator="rk4"), "fatrop"),
    (SingleShooting(N=50, integrator="rk4"), "ipopt"),
    # The spec states the obstacle at the nodes: collocation compared on the same statement
    # (its default, at the collocation points too, is stricter: tf 0.6 % longer).
    (DirectCollocation(N=50, degree=3, path_at="nodes"), "ipopt"),
    (DirectCollocation(N=50, degree=3, scheme="legendre", path_at="nodes"), "ipopt"),
    (DirectCollocation(N=50, degree=3, path_at="nodes"), "fatrop"),
    (MultipleShooting(N=50, integrator="euler"), "sqpmethod"),
]


@pytest.mark.parametrize("transcription, solver", P3_COMBOS, ids=repr)
def test_p3_every_combination_from_the_plan_reaches_its_optimum(
    transcription, solver, p3_two_stage):
    sol = build_p3().solve(transcription, solver=solver, guess=p3_two_stage)
    assert sol.success, sol.message
    assert sol.tf == pytest.approx(p3_two_stage.tf, rel=5e-3)
    sol.resimulate("cvodes")
    euler = "euler" in repr(transcription)
    # Euler with h = 0.17 s drifts by about a metre on this vehicle; the others do not.
    assert sol.stats.resim["node_error"] < (2.0 if euler else 1e-2)


@pytest.mark.slow
def test_p3_cvodes(p3_two_stage):
    sol = build_p3().solve(MultipleShooting(N=50, integrator="cvodes"), guess=p3_two_stage)
    assert sol.success and sol.tf == pytest.approx(p3_two_stage.tf, rel=5e-3)


def test_resimulation_defect_euler_against_smooth_plans():
    ocp = build_p1(1.0)
    euler = ocp.solve(MultipleShooting(N=50, integrator="euler")).resimulate("cvodes")
    rk4 = ocp.solve(MultipleShooting(N=50, integrator="rk4")).resimulate("cvodes")
    dc = ocp.solve(DirectCollocation(N=50)).resimulate("cvodes")
    # Euler's local error h^2/2 * |x''| ~ (0.29)^2/2 * 0.5^2 per step, accumulated over 50.
    assert 1e-2 < euler.node_error < 0.2
    assert rk4.node_error < 1e-5 and dc.node_error < 1e-5
    assert euler.node_error > 1e3 * max(rk4.node_error, dc.node_error)
    # RK4 and CVODES re-simulations agree.
    again = ocp.solve(MultipleShooting(N=50, integrator="euler")).resimulate("rk4", refine=20)
    assert again.node_error == pytest.approx(euler.node_error, rel=1e-4)


# -- analytic optima ---------------------------------------------------------------------

def _double_integrator():
    return Model(states=["x", "v"], controls=["u"],
                 ode=lambda x, u, p: ca.vertcat(x["v"], u["u"]),
                 control_bounds={"u": (-1.0, 1.0)}, name="di1")


def min_time_ocp():
    ocp = OCP(_double_integrator(), horizon=FreeTime(guess=3.0))
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(terminal=lambda xf, tf: tf)
    return ocp


def block_move_ocp():
    model = Model(states=["x", "v"], controls=["u"],
                  ode=lambda x, u, p: ca.vertcat(x["v"], u["u"]), name="block")
    ocp = OCP(model, horizon=1.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    return ocp


def lq_ocp():
    """min int_0^1 x^2 + u^2, x' = u, x(0) = 1, x(1) free: J* = tanh(1)."""
    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: u["u"], name="lq")
    ocp = OCP(model, horizon=1.0)
    ocp.initial_state([1.0])
    ocp.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    return ocp


@pytest.mark.parametrize("transcription", [
    MultipleShooting(N=20, integrator="rk4"), MultipleShooting(N=20, integrator="euler"),
    DirectCollocation(N=20, degree=3), SingleShooting(N=20),
], ids=repr)
def test_double_integrator_minimum_time(transcription):
    sol = min_time_ocp().solve(transcription)
    assert sol.success
    # Bang-bang with the switch at t = 1, a node of every even mesh: exact for
    # integrators that are exact on x'' = const (RK4, collocation); Euler is O(h).
    tol = 0.11 if transcription.key()[-2:] == ("euler", 1) else 1e-6
    assert sol.tf == pytest.approx(2.0, abs=tol)
    if tol < 1e-3:
        np.testing.assert_allclose(sol.control("u")[:10], 1.0, atol=1e-5)
        np.testing.assert_allclose(sol.control("u")[10:], -1.0, atol=1e-5)


@pytest.mark.parametrize("degree", [3, 4, 5])
@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_block_move_collocation_is_exact(degree, scheme):
    sol = block_move_ocp().solve(DirectCollocation(N=20, degree=degree, scheme=scheme))
    assert sol.cost == pytest.approx(12.0, abs=1e-6)
    # u* = 6 - 12 t, linear: collocated controls of degree >= 2 represent it.
    t = np.linspace(0, 1, 7)
    np.testing.assert_allclose(sol.u_at(t)[:, 0], 6 - 12 * t, atol=1e-5)


def test_block_move_rk4_multiple_shooting():
    sol = block_move_ocp().solve(MultipleShooting(N=20, integrator="rk4"))
    # Piecewise-constant controls: J_N = 12 / (1 - h^2) to O(h^4) (discrete optimum).
    assert sol.cost == pytest.approx(12.0, rel=1e-3 + 12 * 0.05**2)
    assert abs(sol.cost - 12.0) < 0.04


def _order(errors, Ns):
    return -np.polyfit(np.log(Ns), np.log(errors), 1)[0]


@pytest.mark.parametrize(
    "make, expected",
    [
        (lambda N: MultipleShooting(N=N, integrator="euler"), 1.0),
        (lambda N: MultipleShooting(N=N, integrator="rk4"), 2.0),  # control-limited: h^2
        (lambda N: DirectCollocation(N=N, degree=2), 3.0),  # Radau 2d - 1
        (lambda N: DirectCollocation(N=N, degree=1), 1.0),  # implicit Euler
    ],
    ids=["ms-euler", "ms-rk4", "radau-2", "radau-1"],
)
def test_objective_error_shrinks_at_the_promised_order(make, expected):
    Ns = [8, 16, 32]
    ocp = lq_ocp()
    errors = [
        abs(ocp.solve(make(N), solver_options={"tol": 1e-12}).cost - np.tanh(1.0)) for N in Ns]
    assert _order(errors, Ns) == pytest.approx(expected, abs=0.3)


def test_collocated_controls_survive_save_and_load(tmp_path):
    from ocpkit.ocp import Solution

    sol = block_move_ocp().solve(DirectCollocation(N=10, degree=3))
    back = Solution.load(sol.save(tmp_path / "dc"))
    t = np.linspace(0, 1, 9)
    np.testing.assert_allclose(back.u_at(t), sol.u_at(t))
    np.testing.assert_allclose(back.u_at(t)[:, 0], 6 - 12 * t, atol=1e-5)
