"""Phases: a Trajectory of OCPs joined in time (issue 13)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench._library import builtin_problems
from ocpkit.bench.reference import p1_ocp
from ocpkit.dynamics import Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import (
    OCP,
    DirectCollocation,
    FreeTime,
    MultipleShooting,
    Trajectory,
    TrajectorySolution,
)

QUIET = {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-10}


def _di(damping: float = 0.0, bounded: bool = True) -> Model:
    bounds = {"u": (-1.0, 1.0)} if bounded else None
    return Model(states=["x", "v"], controls=["u"],
                 ode=lambda x, u, p: [x["v"], -damping * x["v"] + u["u"]],
                 control_bounds=bounds, name=f"di{damping:g}")


def _min_time_phases(split: float = 0.5):
    a = OCP(_di(), horizon=FreeTime(guess=1.0, lower=0.1, upper=5.0))
    a.initial_state([0.0, 0.0])
    a.final_state(x=split)
    a.minimize(terminal=lambda xf, tf: tf)
    b = OCP(_di(), horizon=FreeTime(guess=1.0, lower=0.1, upper=5.0))
    b.final_state([1.0, 0.0])
    b.minimize(terminal=lambda xf, tf: tf)
    return a, b


# -- one phase is the plain OCP ------------------------------------------------------------
@pytest.mark.parametrize("tr", [MultipleShooting(N=12, integrator="rk4"), DirectCollocation(N=8)],
                         ids=["ms-rk4", "dc"])
@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_one_phase_builds_the_plain_ocp_nlp(tr, solver):
    ocp = p1_ocp(1.0)
    plain = ocp.build(tr, solver)
    built = Trajectory([ocp]).build(tr, solver)
    nlp = built.nlp
    assert (nlp.maps.nw, nlp.maps.ng) == (plain.maps.nw, plain.maps.ng)
    assert nlp.sizes() == plain.sizes()
    rng = np.random.default_rng(3)
    w = rng.uniform(-1.0, 1.0, plain.maps.nw)
    pv = ocp._p_value()
    fa = ca.Function("a", [plain.w, plain.p], [plain.f, plain.g])
    fb = ca.Function("b", [nlp.w, nlp.p], [nlp.f, nlp.g])
    (f1, g1), (f2, g2) = fa(w, pv), fb(w, pv)
    assert abs(float(f1) - float(f2)) <= 1e-10
    np.testing.assert_allclose(np.asarray(g2).ravel(), np.asarray(g1).ravel(), rtol=0, atol=1e-10)
    sol = ocp.solve(tr, solver)
    tsol = Trajectory([ocp]).solve(tr, solver)
    assert sol.success and tsol.success
    assert abs(tsol.cost - sol.cost) <= 1e-10 * max(1.0, abs(sol.cost))
    np.testing.assert_allclose(tsol.phases[0].x, sol.x, atol=1e-8)
    np.testing.assert_allclose(tsol.t, sol.t, atol=1e-10)


# -- split problems reach the single-phase optimum -----------------------------------------
def test_min_time_double_integrator_mixed_transcriptions():
    a, b = _min_time_phases(0.5)
    traj = Trajectory([a, b], names=["accelerate", "brake"])
    tsol = traj.solve([DirectCollocation(N=10), MultipleShooting(N=10, integrator="rk4")],
                      solver_options=QUIET)
    tsol.raise_for_status()
    assert abs(tsol.cost - 2.0) < 1e-6
    assert abs(tsol.tf - 2.0) < 1e-6
    np.testing.assert_allclose(tsol.start_times, [0.0, 1.0], atol=1e-6)
    # physical time: phase 1 starts where phase 0 ends; the junction node appears once
    assert tsol.phases[1].t[0] == pytest.approx(tsol.phases[0].t[-1], abs=1e-12)
    assert tsol.t.shape == (21,) and np.all(np.diff(tsol.t) > 0)
    np.testing.assert_allclose(tsol.phases[0].x[-1], tsol.phases[1].x[0], atol=1e-8)
    np.testing.assert_allclose(tsol.phases[0].u, 1.0, atol=1e-5)
    np.testing.assert_allclose(tsol.phases[1].u, -1.0, atol=1e-5)
    # x_at in physical time: the collocation polynomial (exact for x = t^2 / 2) in phase 0,
    # the RK4 integrator (exact for a quadratic) in phase 1: x = 1 - (2 - t)^2 / 2
    t0, t1 = tsol.phases[0].t[-1], tsol.tf
    assert tsol.phases[0].x_at(0.55)[0] == pytest.approx(0.55 ** 2 / 2, abs=1e-6)
    assert tsol.phases[1].x_at(1.55)[0] == pytest.approx(1 - (t1 - 1.55) ** 2 / 2, abs=1e-6)
    assert t0 == pytest.approx(1.0, abs=1e-6)


def test_brachistochrone_in_two_phases_reaches_the_single_phase_optimum():
    # the bench library's brachistochrone, split at a point free in space and time
    traj = {p.name: p for p in builtin_problems()}["brachistochrone-2phase"].build()
    tr = [MultipleShooting(N=20, integrator="rk4"), DirectCollocation(N=15)]
    tsol = traj.solve(tr, solver_options=QUIET)
    tsol.raise_for_status()
    assert tsol.tf == pytest.approx(1.8016031225, abs=2e-5)
    assert tsol.cost == pytest.approx(tsol.tf, abs=1e-10)
    t1 = tsol.phases[0].tf
    assert 0.05 < t1 < tsol.tf - 0.05  # a genuine split
    x_end = tsol.phases[1].x[-1]
    assert x_end[0] == pytest.approx(10.0, abs=1e-8) and x_end[1] == pytest.approx(5.0, abs=1e-8)


# -- against plain casadi.Opti scripts of the same discretization --------------------------
def _euler_opti(nv_shared: bool):
    """Phase 0: x'' = u/m on a free horizon (N0 = 8); phase 1: x'' = -0.5 x' + u/m on
    1.5 s (N1 = 5), tracking x = 0.2 t in physical time. Forward Euler, left sums.
    """
    opti = ca.Opti()
    N0, N1 = 8, 5
    T0 = opti.variable()
    m = opti.variable() if nv_shared else 1.0
    X0, U0 = opti.variable(2, N0 + 1), opti.variable(1, N0)
    X1, U1 = opti.variable(2, N1 + 1), opti.variable(1, N1)
    J = T0
    h0, h1 = T0 / N0, 1.5 / N1
    for k in range(N0):
        f = ca.vertcat(X0[1, k], U0[k] / m)
        opti.subject_to(X0[:, k + 1] == X0[:, k] + h0 * f)
        J += h0 * U0[k] ** 2
    for k in range(N1):
        t = T0 + k * h1
        f = ca.vertcat(X1[1, k], -0.5 * X1[1, k] + U1[k] / m)
        opti.subject_to(X1[:, k + 1] == X1[:, k] + h1 * f)
        J += h1 * (U1[k] ** 2 + 10.0 * (X1[0, k] - 0.2 * t) ** 2)
    opti.subject_to(X0[:, 0] == ca.vertcat(0.0, 0.0))
    opti.subject_to(X1[:, 0] == X0[:, N0])
    opti.subject_to(X1[:, N1] == ca.vertcat(1.0, 0.0))
    opti.subject_to(opti.bounded(0.2, T0, 5.0))
    opti.subject_to(opti.bounded(-2.0, ca.vec(U0), 2.0))
    if nv_shared:
        opti.subject_to(opti.bounded(0.5, m, 2.0))
        J += (m - 1.5) ** 2
        opti.set_initial(m, 1.0)
    opti.set_initial(T0, 1.0)
    opti.minimize(J)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-12})
    s = opti.solve()
    return (float(s.value(J)), float(s.value(T0)), np.array(s.value(X1)).T,
            float(s.value(m)) if nv_shared else None)


def _euler_phases(nv_shared: bool):
    params = {"m": 1.0}
    m0 = Model(states=["x", "v"], controls=["u"], params=params,
               ode=lambda x, u, p: [x["v"], u["u"] / p["m"]], control_bounds={"u": (-2, 2)})
    m1 = Model(states=["x", "v"], controls=["u"], params=params,
               ode=lambda x, u, p: [x["v"], -0.5 * x["v"] + u["u"] / p["m"]])
    a = OCP(m0, horizon=FreeTime(guess=1.0, lower=0.2, upper=5.0))
    b = OCP(m1, horizon=1.5)
    if nv_shared:
        ma = a.variable("m", guess=1.0, lower=0.5, upper=2.0)
        mb = b.variable("m", guess=1.0, lower=0.5, upper=2.0)
        a.minimize(running=lambda x, u: u["u"] ** 2,
                   terminal=lambda xf, tf: tf + 0.5 * (ma - 1.5) ** 2)
    else:
        a.minimize(running=lambda x, u: u["u"] ** 2, terminal=lambda xf, tf: tf)
    a.initial_state([0.0, 0.0])
    t = b.t
    if nv_shared:
        b.minimize(running=lambda x, u: u["u"] ** 2 + 10.0 * (x["x"] - 0.2 * t) ** 2,
                   terminal=lambda xf, tf: 0.5 * (mb - 1.5) ** 2)
    else:
        b.minimize(running=lambda x, u: u["u"] ** 2 + 10.0 * (x["x"] - 0.2 * t) ** 2)
    b.final_state([1.0, 0.0])
    return a, b


@pytest.mark.parametrize("shared", [False, True], ids=["dynamics", "shared-variable"])
def test_two_phases_against_opti(shared):
    J, T0, X1, m = _euler_opti(shared)
    a, b = _euler_phases(shared)
    tr = [MultipleShooting(N=8, integrator="euler"), MultipleShooting(N=5, integrator="euler")]
    tsol = Trajectory([a, b]).solve(tr, solver_options={**QUIET, "ipopt.tol": 1e-12})
    tsol.raise_for_status()
    assert tsol.cost == pytest.approx(J, abs=1e-8)
    assert tsol.phases[0].tf == pytest.approx(T0, abs=1e-8)
    np.testing.assert_allclose(tsol.phases[1].x, X1, atol=1e-8)
    np.testing.assert_allclose(tsol.phases[1].t, T0 + np.linspace(0, 1.5, 6), atol=1e-8)
    if shared:
        assert tsol.phases[0].variables["m"][0] == pytest.approx(m, abs=1e-8)
        assert tsol.phases[1].variables["m"][0] == pytest.approx(m, abs=1e-8)
    # fatrop: the same optimum, phase after phase (the t0 of phase 1 is fixed by phase 0's
    # free duration, so only a problem without ocp.t after a free phase is stage-wise)
    if not shared:
        with pytest.raises(OCPDefinitionError, match="stage-wise"):
            Trajectory([a, b]).build(tr, "fatrop")


@pytest.mark.parametrize("shared, mixed", [(False, False), (True, False), (False, True)],
                         ids=["plain", "shared-variable", "collocation-then-shooting"])
def test_fatrop_reaches_ipopt_optimum(shared, mixed):
    a, b = _min_time_phases(0.5)
    if shared:  # a speed limit k, one design variable carried across the junction
        ks = [o.variable("k", guess=0.8, lower=0.3, upper=2.0) for o in (a, b)]
        for o, k in zip((a, b), ks):
            o.subject_to_path(lambda x, u, k=k: x["v"] <= k)
        a.minimize(terminal=lambda xf, tf: tf + 0.5 * ks[0])
    tr = MultipleShooting(N=10, integrator="rk4")
    if mixed:
        tr = [DirectCollocation(N=8), tr]
    ref = Trajectory([a, b]).solve(tr, solver_options=QUIET)
    fat = Trajectory([a, b]).solve(tr, "fatrop", {"fatrop.print_level": 0, "print_time": False})
    assert ref.success and fat.success
    assert fat.cost == pytest.approx(ref.cost, abs=1e-6)
    np.testing.assert_allclose(fat.x, ref.x, atol=1e-5)
    if shared:
        k = ref.phases[0].variables["k"][0]
        assert 0.3 < k < 1.0  # the limit binds
        assert fat.phases[1].variables["k"][0] == pytest.approx(k, abs=1e-6)


def test_fatrop_trajectory_reports_its_objective_scale():
    """A cost in the thousands: fatrop's objective is scaled (IPOPT's rule), reported in the
    trajectory's stats, and the optimum, unscaled, is IPOPT's.
    """
    a, b = _min_time_phases(0.5)
    for o in (a, b):
        o.minimize(terminal=lambda xf, tf: 1e4 * tf)
    tr = MultipleShooting(N=10, integrator="rk4")
    ref = Trajectory([a, b]).solve(tr, solver_options=QUIET)
    fat = Trajectory([a, b]).solve(tr, "fatrop", {"fatrop.print_level": 0, "print_time": False})
    assert ref.success and fat.success
    assert ref.stats.objective_scale == 1.0  # IPOPT scales inside
    assert fat.stats.objective_scale == pytest.approx(1e-2, rel=1e-9)  # 100 / |grad f| = 1e4
    assert fat.cost == pytest.approx(ref.cost, rel=1e-7) and fat.cost > 1e4


# -- build once, re-solve, warm starts ----------------------------------------------------
def test_parameters_shared_and_resolved_without_rebuild():
    def phase(x_end):
        o = OCP(_di(bounded=False), horizon=1.0)
        w = o.parameter("w", 1.0)
        o.minimize(running=lambda x, u: w * u["u"] ** 2)
        if x_end is None:
            o.initial_state([0.0, 0.0])
        else:
            o.final_state([x_end, 0.0])
        return o

    traj = Trajectory([phase(None), phase(1.0)])
    tr = MultipleShooting(N=10, integrator="rk4")
    first = traj.solve(tr, solver_options=QUIET)
    traj.set_parameter("w", 3.0)
    second = traj.solve(tr, solver_options=QUIET)
    assert traj.n_builds == 1
    assert second.cost == pytest.approx(3.0 * first.cost, rel=1e-8)  # same plan, cost scaled
    # block move over 2 s: J* = 12 / T^3 = 1.5 with w = 1, exact for piecewise-constant u
    # up to the discretization; the two runs are one NLP with another number
    assert first.cost == pytest.approx(1.5, rel=2e-2)
    traj.phases[1].set_parameter("w", 1.0)
    with pytest.raises(OCPDefinitionError, match="set_parameter"):
        traj.solve(tr, solver_options=QUIET)
    warm = None
    traj.set_parameter("w", 3.0)
    warm = traj.solve(tr, solver_options=QUIET, guess=second)
    assert warm.cost == pytest.approx(second.cost, rel=1e-9)
    assert warm.stats.iterations <= second.stats.iterations
    listed = traj.solve(tr, solver_options=QUIET, guess=[first.phases[0], {"tf": 1.0}])
    assert listed.cost == pytest.approx(second.cost, rel=1e-8)


def test_failure_names_the_phase():
    a, b = _min_time_phases(0.5)
    b.bound_state("v", -0.1, 0.1)  # phase 1 cannot brake from the junction speed
    a.bound_state("v", 0.5, 0.6)
    tsol = Trajectory([a, b], names=["climb", "glide"]).solve(
        MultipleShooting(N=6, integrator="rk4"),
        solver_options={"ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": 30})
    assert not tsol.success
    assert tsol.violations and all(v.name.startswith("phase ") for v in tsol.violations)
    assert any(v.name.startswith("phase 1 (glide): ") or v.name.startswith("phase 0 (climb): ")
               for v in tsol.violations)
    with pytest.raises(Exception, match="did not converge"):
        tsol.raise_for_status()


# -- bad input ----------------------------------------------------------------------------
def _bad(kind):
    a, b = _min_time_phases()
    if kind == "empty":
        Trajectory([])
    elif kind == "non-ocp":
        Trajectory([a, "glide"])
    elif kind == "i>=j":
        Trajectory([a, b]).link(1, 1, lambda xf, x0: xf["v"] == x0["v"])
    elif kind == "out-of-range":
        Trajectory([a, b]).link(0, 2, lambda xf, x0: xf["v"] == x0["v"])
    elif kind == "unknown-state":
        Trajectory([a, b]).link(0, 1, lambda xf, x0: xf["w"] == x0["v"])
    elif kind == "transcriptions":
        Trajectory([a, b]).solve([MultipleShooting(N=4, integrator="euler")] * 3)
    elif kind == "guess":
        Trajectory([a, b]).solve(MultipleShooting(N=4, integrator="euler"), guess=[None])


@pytest.mark.parametrize("kind, match", [
    ("empty", "`phases`"), ("non-ocp", r"`phases\[1\]`"), ("i>=j", "`i`"),
    ("out-of-range", "`j`"), ("unknown-state", "'w'"), ("transcriptions", "`transcription`"),
    ("guess", "`guess`"),
])
def test_bad_input(kind, match):
    with pytest.raises(OCPDefinitionError, match=match):
        _bad(kind)


def test_link_relation_holds():
    a, b = _min_time_phases(0.5)
    b2 = OCP(_di(), horizon=FreeTime(guess=1.0, lower=0.1, upper=5.0))
    b2.final_state([1.0, 0.0])
    b2.minimize(terminal=lambda xf, tf: tf)
    # no continuity: the link alone joins position; speed drops by 0.2 at least
    traj = Trajectory([a, b2], continuity=False)
    traj.link(0, 1, lambda xf, x0: [xf["x"] == x0["x"], x0["v"] <= xf["v"] - 0.2])
    tsol = traj.solve(MultipleShooting(N=10, integrator="rk4"), solver_options=QUIET)
    tsol.raise_for_status()
    x_end, x_start = tsol.phases[0].x[-1], tsol.phases[1].x[0]
    assert x_start[0] == pytest.approx(x_end[0], abs=1e-8)
    assert x_start[1] == pytest.approx(x_end[1] - 0.2, abs=1e-6)  # the speed drop is taken
    assert tsol.t.shape == (22,)  # both junction nodes kept without continuity
    assert isinstance(tsol, TrajectorySolution)


def test_bench_harness_runs_the_two_phase_problem():
    from ocpkit.bench import Case, problems, run_case

    problem = problems()["brachistochrone-2phase"]
    case = Case.make(problem, {"method": "ms", "integrator": "rk4", "N": 30})
    record = run_case(case)
    assert record["success"], record["reason"]
    assert record["objective_rel_error"] < 1e-4
    assert record["tf_error"] < 2e-4
    assert record["resim_defect"] is not None and record["resim_defect"] < 1e-3


def test_save_load_round_trip(tmp_path):
    a, b = _min_time_phases(0.5)
    tsol = Trajectory([a, b], names=["up", "down"]).solve(
        MultipleShooting(N=8, integrator="rk4"), solver_options=QUIET)
    folder = tsol.save(tmp_path / "run")
    back = TrajectorySolution.load(folder)
    assert back.success and back.cost == tsol.cost and back.status == tsol.status
    np.testing.assert_array_equal(back.t, tsol.t)
    np.testing.assert_array_equal(back.x, tsol.x)
    np.testing.assert_array_equal(back.start_times, tsol.start_times)
    np.testing.assert_array_equal(back.phases[1].u, tsol.phases[1].u)
    assert back.stats == tsol.stats
    with pytest.raises(FileNotFoundError, match="`path`"):
        TrajectorySolution.load(tmp_path / "nothing")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "trajectory.json").write_text("{}")
    with pytest.raises(ValueError, match="not written by"):
        TrajectorySolution.load(tmp_path / "bad")


def test_plot_trajectory_marks_the_junctions():
    from ocpkit.phase_plots import plot_trajectory

    a, b = _min_time_phases(0.5)
    tsol = Trajectory([a, b]).solve(MultipleShooting(N=8, integrator="rk4"),
                                    solver_options=QUIET)
    fig = plot_trajectory(tsol, phase_names=["up", "down"], units={"x": "m", "u": "m/s²"})
    axes = fig.axes
    assert [ax.get_ylabel() for ax in axes] == ["x [m]", "v [m/s]", "u [m/s²]"]
    assert axes[-1].get_xlabel() == "time t [s]"
    labels = axes[0].get_legend_handles_labels()[1]
    assert labels[:2] == ["up", "down"] and labels[2].startswith("junction up → down (t = 1")
    lines = [ln for ln in axes[1].get_lines() if ln.get_linestyle() == "--"]
    assert len(lines) == 1 and lines[0].get_xdata()[0] == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(OCPDefinitionError, match="`states`"):
        plot_trajectory(tsol, states=["w"])


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_state_fixed_on_both_sides_of_a_junction_is_not_joined_twice(solver):
    a, b = _min_time_phases(0.5)
    b.initial_state(x=0.5)  # also phase 0's final x: no dependent continuity row
    traj = Trajectory([a, b])
    tr = MultipleShooting(N=10, integrator="rk4")
    built = traj.build(tr, solver)
    labels = built.junction_labels
    assert not any("continuity of state x" in lab for lab in labels)
    assert any("continuity of state v" in lab for lab in labels)
    tsol = traj.solve(tr, solver, {"print_time": False, f"{solver}.print_level": 0})
    assert tsol.success and tsol.cost == pytest.approx(2.0, abs=1e-6)


def test_what_fatrop_cannot_lay_out_is_refused_with_the_reason():
    a, b = _min_time_phases(0.5)
    tr = MultipleShooting(N=4, integrator="euler")
    traj = Trajectory([a, b])
    traj.link(0, 1, lambda xf, x0: x0["v"] <= xf["v"])
    with pytest.raises(OCPDefinitionError, match="link.*stage-wise"):
        traj.build(tr, "fatrop")
    assert traj.build(tr, "ipopt").nlp.maps.ng > 0  # IPOPT takes it
    a, b = _min_time_phases(0.5)
    c = OCP(_di(), horizon=1.0)
    c.final_state([1.0, 0.0])
    c.minimize(running=lambda x, u: u["u"] ** 2)
    b._final.clear()
    for o in (a, c):  # shared by phases 0 and 2, not by phase 1 between them
        o.variable("k", guess=1.0, lower=0.5, upper=2.0)
    with pytest.raises(OCPDefinitionError, match="design variable 'k'.*stage-wise"):
        Trajectory([a, b, c]).build(tr, "fatrop")
    assert Trajectory([a, b, c]).build(tr, "ipopt").nlp.maps.nw > 0


def test_a_nan_junction_row_is_never_success(monkeypatch):
    """The solver's word and finite phases are not enough: a NaN junction row fails, named."""
    import ocpkit.ocp.phases.trajectory as phases_mod

    a, b = _min_time_phases()
    traj = Trajectory([a, b])
    real = phases_mod.call_solver

    def nan_junctions(nlp, w0, pv, bounds, duals):
        res, stats, error, t = real(nlp, w0, pv, bounds, duals)
        res = dict(res)
        g = np.asarray(res["g"], dtype=float).ravel().copy()
        g[traj.build(MultipleShooting(N=6, integrator="euler"),
                     "ipopt").junction_rows] = np.nan
        res["g"] = g
        return res, stats, error, t

    assert traj.solve(MultipleShooting(N=6, integrator="euler"),
                      "ipopt").success  # the same problem, untouched
    monkeypatch.setattr(phases_mod, "call_solver", nan_junctions)
    tsol = traj.solve(MultipleShooting(N=6, integrator="euler"), "ipopt")
    assert not tsol.success and tsol.status == "Invalid_Number_Detected"
    assert tsol.violations and tsol.violations[0].amount == np.inf
    assert "continuity" in tsol.violations[0].name
