"""Mesh refinement: reaching a tolerance on problems with known optima, stopping when it is
met, failing as data, warm starts between rounds.
"""

import copy

import numpy as np
import pytest

from ocpkit.bench.hypersensitive import hypersensitive_ocp, hypersensitive_optimum
from ocpkit.bench.reference import p1_ocp
from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, Refinement
from ocpkit.ocp.refine import NOT_MET, interval_errors, refine_mesh

from .test_sampling import lq_ocp

LQ_OPTIMUM = np.tanh(1.0)


def _assert_stopped_when_met(sol, tol):
    history = sol.stats.mesh_history
    assert sol.success and history[-1]["max_error"] <= tol
    assert all(h["max_error"] > tol for h in history[:-1])  # no round after the tolerance held
    assert [h["N"] for h in history] == sorted({h["N"] for h in history})  # meshes only grow
    assert history[-1]["N"] == sol.N
    for h in history:
        assert set(h) >= {"round", "N", "max_error", "iterations", "build_time", "solve_time"}


def _brachistochrone():
    from ocpkit.bench import get_problem

    p = get_problem("brachistochrone")
    return p.build(), p.initial_guess({"method": "dc", "N": 10}), p.references[0].objective


@pytest.mark.parametrize("case, transcription, tol, cost_tol", [
    # Fixed time, linear dynamics with boundary layers (analytic optimum, dymos's tf = 10).
    ("hypersensitive", DirectCollocation(N=4, degree=3), 1e-7, 1e-7),
    ("hypersensitive", DirectCollocation(N=4, degree=2), 1e-5, 3e-5),  # measured 1.3e-5
    # Free time, nonlinear (dymos's reference value).
    ("brachistochrone", DirectCollocation(N=5, degree=3), 1e-6, 1e-8),
    # Piecewise-constant controls: x' = u is integrated exactly by RK4, so all the error is
    # the controls' (J* = tanh 1).
    ("lq", MultipleShooting(N=4, integrator="rk4"), 1e-5, 2e-5),
], ids=lambda v: v if isinstance(v, str) else repr(v))
def test_refinement_reaches_the_tolerance_on_problems_with_known_optima(
    case, transcription, tol, cost_tol):
    guess = None
    if case == "hypersensitive":
        ocp, optimum = hypersensitive_ocp(10.0), hypersensitive_optimum(10.0)
    elif case == "brachistochrone":
        ocp, guess, optimum = _brachistochrone()
    else:
        ocp, optimum = lq_ocp(), LQ_OPTIMUM
    # shooting="split": the controls' error judged at `tol` too (the default, "order",
    # judges it at sqrt(tol): tests/ocp/test_refine_shooting.py)
    sol = ocp.solve(transcription, solver_options={"tol": 1e-12}, guess=guess,
                    refine=Refinement(tol, shooting="split"))
    _assert_stopped_when_met(sol, tol)
    assert len(sol.stats.mesh_history) >= 2  # the first mesh was not good enough
    first = sol.stats.mesh_history[0]["cost"]
    assert abs(sol.cost - optimum) / optimum < cost_tol < abs(first - optimum) / optimum
    assert "mesh refined" in sol.message


def test_refinement_reaches_the_boundary_layer_optimum_with_a_graded_mesh():
    tf = 50.0
    ocp = hypersensitive_ocp(tf)
    ref = hypersensitive_optimum(tf)
    sol = ocp.solve(DirectCollocation(N=10, degree=3), refine=1e-6)
    _assert_stopped_when_met(sol, 1e-6)
    assert abs(sol.cost - ref) / ref < 1e-6
    # measured: N = 57; a uniform mesh needs 160 for a cost error of 1e-6
    uniform = ocp.solve(DirectCollocation(N=sol.N, degree=3))
    assert abs(uniform.cost - ref) / ref > 10 * abs(sol.cost - ref) / ref
    h = np.diff(sol.t)
    middle = (sol.t[:-1] > 10) & (sol.t[1:] < tf - 10)
    assert h[middle].min() > 5 * h[~middle].min()  # the cruise is coarse, the layers fine


def test_degrees_rise_before_intervals_split():
    ocp, optimum = hypersensitive_ocp(10.0), hypersensitive_optimum(10.0)
    sol = ocp.solve(DirectCollocation(N=8, degree=2),
                    refine=Refinement(1e-6, strategy="degree", max_degree=5))
    assert sol.success
    history = sol.stats.mesh_history
    degrees = [h["degree"] for h in history]
    assert degrees[:4] == [2, 3, 4, 5]  # one degree a round, on the same mesh ...
    assert [h["N"] for h in history[:4]] == [8, 8, 8, 8]
    assert all(h["max_error"] > 1e-6 for h in history[:-1]) and history[-1]["max_error"] <= 1e-6
    errs = [h["max_error"] for h in history[:4]]
    assert errs == sorted(errs, reverse=True)  # ... each lowering the error
    assert abs(sol.cost - optimum) / optimum < 1e-6
    if len(history) > 4:  # ... then splitting at the top degree
        assert history[-1]["N"] > 8 and history[-1]["degree"] == 5


def test_a_tolerance_out_of_reach_is_a_failed_solution_with_its_history():
    sol = hypersensitive_ocp(10.0).solve(DirectCollocation(N=3, degree=2),
                                         refine=Refinement(1e-13, max_rounds=2))
    assert not sol.success and sol.status == NOT_MET
    assert "`max_rounds` = 2" in sol.message and "1e-13" in sol.message
    history = sol.stats.mesh_history
    assert len(history) == 2 and all(h["success"] for h in history)
    assert history[1]["max_error"] < history[0]["max_error"]
    assert sol.summary()["mesh_history"][1]["N"] == sol.N
    with pytest.raises(Exception, match="max_rounds"):
        sol.raise_for_status()


def test_max_intervals_stops_refinement():
    sol = hypersensitive_ocp(10.0).solve(DirectCollocation(N=3, degree=1),
                                         refine=Refinement(1e-10, max_intervals=40))
    assert not sol.success and sol.status == NOT_MET
    assert "`max_intervals` = 40" in sol.message
    assert sol.N <= 40


def test_warm_started_rounds_take_fewer_iterations_than_cold_starts():
    # Nonlinear hyper-sensitive problem (x' = -x^3 + u), and P1 with its obstacle.
    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: -x["x"] ** 3 + u["u"])
    nhs = OCP(model, horizon=50.0)
    nhs.initial_state([1.5])
    nhs.final_state([1.0])
    nhs.minimize(running=lambda x, u: 0.5 * (x["x"] ** 2 + u["u"] ** 2))
    for ocp, first, tol in [(nhs, DirectCollocation(N=10), 1e-6),
                            (p1_ocp(1.0), DirectCollocation(N=20), 1e-5)]:
        sol = ocp.solve(first, refine=tol)
        assert sol.success
        history = sol.stats.mesh_history
        assert len(history) >= 2
        # Cold solves on the meshes of the later rounds, from the default guess.
        warm_total = cold_total = 0
        mesh = np.diff(sol.t) / sol.tf
        cold_tr = copy.copy(first)
        cold_tr.N, cold_tr.mesh = mesh.size, mesh
        cold = ocp.solve(cold_tr)
        assert cold.success and cold.cost == pytest.approx(sol.cost, rel=1e-6)
        assert history[-1]["iterations"] < cold.stats.iterations
        warm_total = sum(h["iterations"] for h in history[1:])
        cold_total = cold.stats.iterations * (len(history) - 1)
        # measured: nhs 11 warm iterations in 4 rounds against 8 cold each; P1 3 against 10
        assert warm_total < cold_total


def test_interval_errors_find_the_boundary_layers():
    tf = 50.0
    sol = hypersensitive_ocp(tf).solve(DirectCollocation(N=25, degree=3))
    err = interval_errors(sol)
    assert err.shape == (25,) and np.all(np.isfinite(err))
    assert err[0] > 100 * np.median(err) and err[-1] > 100 * np.median(err)


def test_refine_mesh_splits_by_the_order():
    mesh = np.full(4, 0.25)
    new = refine_mesh(mesh, np.array([0.0, 1e-6, 16e-6, 1.0]), tol=1e-6, order=4, max_split=4)
    # at or below the tolerance: kept; 16 tol with order 4: 2 parts; far above: max_split
    np.testing.assert_allclose(new, [0.25, 0.25, 0.125, 0.125] + [0.0625] * 4)
    assert new.sum() == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    ({"tol": 0.0}, r"`tol` must be finite and > 0, got 0.0"),
    ({"tol": float("nan")}, r"`tol` must be finite and > 0"),
    ({"tol": "small"}, r"`tol` must be a number, got 'small'"),
    ({"tol": 1e-6, "max_rounds": 0}, r"max_rounds"),
    ({"tol": 1e-6, "max_split": 1}, r"max_split"),
    ({"tol": 1e-6, "points": 0}, r"points"),
    ({"tol": 1e-6, "strategy": "hp"}, r"`strategy` must be one of 'split', 'degree', got 'hp'"),
    ({"tol": 1e-6, "max_degree": 12}, r"`max_degree` must be <= 9, got 12"),
])
def test_refinement_settings_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):  # OCPDefinitionError is a ValueError
        Refinement(**kwargs)


@pytest.mark.parametrize("refine", ["1e-6", True, [1e-6]])
def test_refine_argument_is_checked(refine):
    with pytest.raises(OCPDefinitionError, match="`refine` must be a tolerance"):
        lq_ocp().solve(DirectCollocation(N=3), refine=refine)


@pytest.mark.slow
def test_refinement_with_cvodes_intervals():
    sol = lq_ocp().solve(MultipleShooting(N=4, integrator="cvodes"), refine=1e-4)
    _assert_stopped_when_met(sol, 1e-4)
    assert abs(sol.cost - LQ_OPTIMUM) / LQ_OPTIMUM < 1e-2


def test_mesh_history_survives_save_and_load(tmp_path):
    from ocpkit.ocp import Solution

    sol = hypersensitive_ocp(10.0).solve(DirectCollocation(N=4), refine=1e-6)
    back = Solution.load(sol.save(tmp_path / "refined"))
    assert back.stats.mesh_history == sol.stats.mesh_history
    ts = np.linspace(0.0, 10.0, 41)
    np.testing.assert_allclose(back.x_at(ts), sol.x_at(ts), rtol=0, atol=1e-15)
