"""NaN is never success: the issue's reproducers, for every solver, in a subprocess with a
timeout (a hang fails the test instead of freezing CI), and the diagnostics on NaN values.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, MultipleShooting
from ocpkit.ocp.session.diagnostics import violations
from ocpkit.ocp.session.guard import check_start, pushed_start
from tests._small_problems import rest_to_rest

REPRODUCER = textwrap.dedent("""
    import json, sys, time
    import casadi as ca
    from ocpkit.dynamics import Model
    from ocpkit.ocp import OCP, MultipleShooting
    solver, integrator = sys.argv[1], sys.argv[2]
    m = Model(["pos", "vel"], ["force"],
              ode=lambda x, u, p: ca.vertcat(x["vel"], ca.sqrt(-1 - x["pos"] ** 2)))
    o = OCP(m, 2.0); o.initial_state([0, 0]); o.final_state([1, 0])
    o.minimize(running=lambda x, u: u["force"] ** 2)
    kw = {} if integrator == "default" else {"integrator": integrator}
    o.build(MultipleShooting(N=3, **kw), solver=solver)
    t0 = time.perf_counter()
    s = o.solve(MultipleShooting(N=3, **kw), solver=solver)
    print(json.dumps({"seconds": time.perf_counter() - t0, "success": s.success,
                      "status": s.status, "max_violation": s.stats.max_violation,
                      "violations": [v.name for v in s.violations], "message": s.message}))
""")


@pytest.mark.parametrize("integrator", ["default", "rk4"])
@pytest.mark.parametrize("solver", ["ipopt", "fatrop", "sqpmethod"])
def test_nan_dynamics_fail_fast_and_named(solver, integrator):
    # fatrop with Euler used to spin forever (ignoring SIGINT), with RK4 it reported success
    # after 0 iterations with NaN constraints.
    proc = subprocess.run([sys.executable, "-c", REPRODUCER, solver, integrator],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["seconds"] < 2.0
    assert out["success"] is False
    assert out["status"] == "Invalid_Number_Detected"
    assert out["max_violation"] == float("inf")
    assert any("continuity of vel at interval 0 is NaN" in v for v in out["violations"])
    assert "NaN or inf at the start point" in out["message"]


def test_violations_count_nan_as_infinite_and_name_it():
    o = rest_to_rest()
    sol = o.solve(MultipleShooting(N=4, integrator="euler"))
    assert sol.success
    nlp = o.build(MultipleShooting(N=4, integrator="euler"))
    bounds = o._numbers(nlp)
    w = sol._w.copy()
    g = np.asarray(nlp.solver.get_function("nlp_g")(w, np.zeros(0))).ravel()
    found, worst = violations(nlp, w, g, bounds)
    assert worst < 1e-6 and found == []
    g[2] = np.nan
    w[0] = np.inf
    found, worst = violations(nlp, w, g, bounds)
    assert worst == np.inf
    names = [v.name for v in found]
    assert f"{nlp.row_label(2)} is NaN" in names
    assert any(n.endswith("the variable is inf") for n in names)
    assert all(v.amount == np.inf for v in found[:2])


def test_nan_cost_is_not_success():
    # A cost that is NaN everywhere except where the solver never looks: the guard names it.
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]))
    o = OCP(m, 2.0)
    o.initial_state([0, 0])
    o.final_state([1, 0])
    o.minimize(running=lambda x, u: ca.log(-1 - u["force"] ** 2))
    for solver in ("ipopt", "sqpmethod", "fatrop"):
        sol = o.solve(MultipleShooting(N=3, integrator="euler"), solver=solver)
        assert not sol.success
        assert sol.violations[0].name.startswith("the cost is NaN")
        assert sol.stats.iterations == 0


def test_the_start_point_is_moved_inside_the_bounds_as_ipopt_moves_it():
    lbx = np.array([0.0, -np.inf, 0.0, 1.0])
    ubx = np.array([np.inf, np.inf, 1e-3, 1.0])
    w = pushed_start(np.array([0.0, 5.0, 0.0, 3.0]), lbx, ubx)
    # 0 -> 0.01 (push 1e-2 * max(1, |0|)); free unchanged; a narrow range: a 1e-2
    # fraction of it; a fixed variable takes its value.
    np.testing.assert_allclose(w, [1e-2, 5.0, 1e-5, 1.0])


def test_no_false_alarm_where_the_solver_pushes_off_a_bound():
    # sqrt(v) has an infinite derivative at v = 0, the guess; IPOPT starts at v >= 0.01.
    m = Model(["pos"], ["v"], ode=lambda x, u, p: ca.vertcat(ca.sqrt(u["v"])))
    o = OCP(m, 1.0)
    o.initial_state([0.0])
    o.final_state([0.5])
    o.bound_control("v", 0.0, 4.0)
    o.minimize(running=lambda x, u: u["v"] ** 2)
    nlp = o.build(MultipleShooting(N=5, integrator="euler"))
    lbx, ubx, _, _ = o._numbers(nlp)
    w0 = np.zeros(nlp.maps.nw)
    assert check_start(nlp, w0, np.zeros(0), (lbx, ubx)) is None
    sol = o.solve(MultipleShooting(N=5, integrator="euler"))
    assert sol.success
    # v = (0.5 / 1)^2 = 0.25 keeps pos' = 0.5 constant: the least-effort control.
    np.testing.assert_allclose(sol.u[:, 0], 0.25, rtol=1e-5)


COST_NAN_MID_SOLVE = textwrap.dedent("""
    import json, time
    import casadi as ca
    from ocpkit.dynamics import Model
    from ocpkit.ocp import OCP, MultipleShooting
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]))
    o = OCP(m, 2.0); o.initial_state([0, 0]); o.final_state([0.5, 0])
    # finite at the start; the optimum pushes pos past 1, where sqrt(1 - pos^2) is NaN
    o.minimize(running=lambda x, u: 0.01 * u["force"] ** 2 - 100 * x["pos"]
               - ca.sqrt(1 - x["pos"] ** 2))
    o.build(MultipleShooting(N=10, integrator="euler"), solver="fatrop")
    t0 = time.perf_counter()
    s = o.solve(MultipleShooting(N=10, integrator="euler"), solver="fatrop")
    print(json.dumps({"seconds": time.perf_counter() - t0, "success": s.success,
                      "status": s.status, "violations": [v.name for v in s.violations]}))
""")


def test_fatrop_with_a_nan_cost_mid_solve_returns_and_says_so():
    # It used to spin forever in fatrop's inertia correction (see ocpkit/ocp/sanitize.py).
    proc = subprocess.run([sys.executable, "-c", COST_NAN_MID_SOLVE], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["seconds"] < 2.0
    assert out["success"] is False and out["status"] == "Invalid_Number_Detected"
    assert out["violations"][0] == "the cost is NaN"


MID_SOLVE = textwrap.dedent("""
    import json, sys, time
    import casadi as ca
    from ocpkit.dynamics import Model
    from ocpkit.ocp import OCP, MultipleShooting
    extra = json.loads(sys.argv[1])
    # finite at the start; the steps push pos past the domain, where the dynamics are NaN
    CASES = [
        ("euler", 10, lambda x, u: u["force"] + 0.1 * ca.sqrt(1.5 - x["pos"] ** 2)),
        ("euler", 20, lambda x, u: u["force"] + 0.1 * ca.sqrt(1.5 - x["pos"] ** 2)),
        ("euler", 10, lambda x, u: u["force"] + 0.1 * (1.3 - x["pos"]) ** 0.5),
        ("euler", 10, lambda x, u: u["force"] + ca.acos(x["pos"] - 0.2)),
        ("rk4", 10, lambda x, u: u["force"] + 0.1 * ca.sqrt(1.5 - x["pos"] ** 2)),
        ("rk4", 5, lambda x, u: u["force"] + 0.1 * ca.sqrt(1.5 - x["pos"] ** 2)),
        ("rk4", 10, lambda x, u: u["force"] + ca.acos(x["pos"] - 0.2)),
    ]
    for integrator, N, acc in CASES[:int(sys.argv[2])]:
        m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], acc(x, u)))
        o = OCP(m, 2.0); o.initial_state([0, 0]); o.final_state([0.5, 0])
        o.minimize(running=lambda x, u: 0.01 * u["force"] ** 2 - 100 * x["pos"])
        tr = MultipleShooting(N=N, integrator=integrator)
        o.build(tr, solver="fatrop", solver_options=extra)
        t0 = time.perf_counter()
        s = o.solve(tr, solver="fatrop", solver_options=extra)
        print(json.dumps({"case": f"{integrator} N={N}", "seconds": time.perf_counter() - t0,
                          "success": s.success, "status": s.status,
                          "max_violation": s.stats.max_violation,
                          "violations": [v.name for v in s.violations]}), flush=True)
""")


def test_fatrop_nan_dynamics_mid_solve_returns():
    # Each case used to spin forever in fatrop's inertia correction: its soft restoration
    # step accepts a trial point without checking that it could be evaluated, NaN dynamics
    # included. With that step off (ocpkit's default) the line search backtracks instead.
    proc = subprocess.run([sys.executable, "-c", MID_SOLVE, "{}", "7"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    outs = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert len(outs) == 7
    for out in outs:
        assert out["seconds"] < 2.0, out
        assert out["success"] is False, out
        if out["status"] == "Invalid_Number_Detected":  # a NaN iterate: named
            assert out["max_violation"] == float("inf"), out
            assert any(v.endswith(" is NaN") for v in out["violations"]), out
    # the reproducer of the old strict xfail: fatrop stops on a NaN iterate, which is named
    assert outs[0]["status"] == "Invalid_Number_Detected"
    assert any(v.startswith("continuity of vel at interval") and v.endswith(" is NaN")
               for v in outs[0]["violations"])


@pytest.mark.slow
def test_fatrop_soft_restoration_is_what_hangs():
    # The cause, kept as evidence: with fatrop's soft restoration back on (fatrop's own
    # default), the first case spins forever in fatrop; the watchdog now stops it and names
    # it (it used to time the subprocess out).
    extra = '{"fatrop.soft_rest_pd_error_reduction_factor": 0.9999}'
    proc = subprocess.run([sys.executable, "-c", MID_SOLVE, extra, "1"], capture_output=True,
                          text=True, timeout=30)
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["status"] == "Watchdog_Timeout" and out["success"] is False
    assert 8.0 < out["seconds"] < 10.0


INF_DERIVATIVE = textwrap.dedent("""
    import json, sys, time
    import casadi as ca
    from ocpkit.dynamics import Model
    from ocpkit.ocp import OCP, MultipleShooting, DirectCollocation
    m = Model(["pos", "vel"], ["force"],
              ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"] + 0.1 * (1.3 - x["pos"]) ** 0.5))
    o = OCP(m, 2.0); o.initial_state([0, 0]); o.final_state([0.5, 0])
    o.minimize(running=lambda x, u: 0.01 * u["force"] ** 2 - 100 * x["pos"])
    # about iteration 92 an RK4 stage lands on pos = 1.3: finite values, infinite Jacobian
    tr = (MultipleShooting(N=10, integrator="rk4") if sys.argv[1] == "ms"
          else DirectCollocation(N=10))
    o.build(tr, solver="fatrop")
    t0 = time.perf_counter()
    s = o.solve(tr, solver="fatrop")
    print(json.dumps({"seconds": time.perf_counter() - t0, "success": s.success,
                      "status": s.status, "message": s.message}))
""")


@pytest.mark.parametrize("transcription", [
    "ms", pytest.param("collocation", marks=pytest.mark.slow)])
def test_fatrop_inf_derivative_ends_in_a_named_failure(transcription):
    # fatrop spins forever where the values are finite but a derivative is not: its inertia
    # correction has no bound and ignores max_iter and signals. The watchdog
    # (ocpkit/ocp/solvers/watchdog.py) kills the forked solve and names it.
    proc = subprocess.run([sys.executable, "-c", INF_DERIVATIVE, transcription],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["seconds"] < 10.0
    assert out["success"] is False and out["status"] == "Watchdog_Timeout"
    assert re.search(r"fatrop did not return within 8(\.\d+)? s", out["message"]), out
    assert out["seconds"] > 8.0  # the limit of a small NLP: 8 s and 1 ms a variable


@pytest.mark.parametrize("transcription, solver", [
    (lambda: MultipleShooting(N=3, integrator="cvodes"), "fatrop"),
    (lambda: MultipleShooting(N=3, integrator="cvodes"), "ipopt"),
    (lambda: __import__("ocpkit.ocp", fromlist=["SingleShooting"]).SingleShooting(
        N=3, integrator="cvodes"), "ipopt"),
], ids=["ms-cvodes-fatrop", "ms-cvodes-ipopt", "ss-cvodes-ipopt"])
def test_an_integrator_that_fails_on_nan_is_reported_not_raised(transcription, solver):
    m = Model(["pos", "vel"], ["force"],
              ode=lambda x, u, p: ca.vertcat(x["vel"], ca.sqrt(-1 - x["pos"] ** 2)))
    o = OCP(m, 2.0)
    o.initial_state([0, 0])
    o.final_state([1, 0])
    o.minimize(running=lambda x, u: u["force"] ** 2)
    sol = o.solve(transcription(), solver=solver)
    assert not sol.success and sol.status == "Invalid_Number_Detected"
    assert sol.violations[0].name.startswith("the cost and constraints cannot be evaluated")
    assert "CV_FIRST_RHSFUNC_ERR" in sol.violations[0].name
    assert sol.stats.iterations == 0


def test_the_sanitized_cost_equals_the_cost_where_it_is_finite():
    from ocpkit.ocp.solvers.sanitize import SENTINEL, restore_nonfinite, sanitized_problem

    w = ca.SX.sym("w", 3)
    f = ca.sqrt(1 - w[0] ** 2) + w[1] ** 2 * w[2] + ca.log(w[2])
    g = ca.vertcat(w[0] + w[1], w[2] - w[0] ** 2)
    san = sanitized_problem({"x": w, "f": f, "g": g, "p": ca.SX(0, 1)})
    raw_fn = ca.Function("raw", [w], [f, ca.gradient(f, w), ca.hessian(f, w)[0]])
    san_fn = ca.Function("san", [w], [san["f"], ca.gradient(san["f"], w),
                                      ca.hessian(san["f"], w)[0]])
    rng = np.random.default_rng(11)
    for point in rng.uniform([-0.9, -2.0, 0.1], [0.9, 2.0, 3.0], size=(20, 3)):
        for a, b in zip(raw_fn(point), san_fn(point)):
            np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-14, atol=0)
    assert san["g"] is g  # constraints untouched
    # where the cost is NaN the sanitized cost is the sentinel, which reads as NaN again
    value = float(san_fn([1.5, 0.0, 1.0])[0])
    assert value == SENTINEL
    assert np.isnan(restore_nonfinite(np.array([value, 1.0]))).tolist() == [True, False]
