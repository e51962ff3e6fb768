"""sqp_hpipm: CasADi's SQP with HPIPM on the NLP's stage structure (issue 21, part 2)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench.reference import p1_ocp
from ocpkit.controllers import MPC
from ocpkit.dynamics import DoubleIntegrator, Model
from ocpkit.errors import OCPDefinitionError, OptionError
from ocpkit.ocp import OCP, SOLVERS, MultipleShooting
from ocpkit.ocp.nlp.stages import StageStructure, structure_of


def _lq() -> OCP:
    """A double integrator, quadratic cost, fixed ends: its NLP is one QP."""
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]))
    ocp = OCP(m, 2.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["force"] ** 2 + 0.5 * x["pos"] ** 2)
    return ocp


def test_p1_reaches_ipopts_optimum():
    tr = MultipleShooting(N=50, integrator="euler")
    ref = p1_ocp(1.0).solve(tr)
    sol = p1_ocp(1.0).solve(tr, solver="sqp_hpipm")
    assert sol.success and sol.stats.solver == "sqp_hpipm"
    assert ref.success and ref.cost == pytest.approx(19.07290, abs=1e-5)  # the spec's SE optimum
    assert sol.cost == pytest.approx(ref.cost, rel=1e-6)
    assert sol.tf == pytest.approx(ref.tf, rel=1e-5)
    np.testing.assert_allclose(sol.x, ref.x, atol=1e-4)
    assert sol.stats.max_violation < 1e-8
    assert sol.stats.iterations < 20  # the exact Hessian, eigenvalues clipped stage by stage


def test_an_lq_problem_is_solved_by_one_sqp_step():
    tr = MultipleShooting(N=20, integrator="rk4")
    ref = _lq().solve(tr)
    step = _lq().solve(tr, solver="sqp_hpipm", solver_options={"max_iter": 1})  # one QP
    assert step.stats.iterations == 1
    np.testing.assert_allclose(step.x, ref.x, atol=1e-7)
    np.testing.assert_allclose(step.u, ref.u, atol=1e-7)
    assert step.cost == pytest.approx(ref.cost, rel=1e-8)
    full = _lq().solve(tr, solver="sqp_hpipm")
    assert full.success and full.stats.iterations <= 2  # the step, then the KKT test


def test_the_stage_structure_of_p1():
    N = 10
    ocp = p1_ocp(1.0)
    nlp = ocp.build(MultipleShooting(N=N, integrator="euler"), "sqp_hpipm")
    st = nlp.stages
    # states and the free final time at every node, (v, om) at all but the last
    assert st == StageStructure(N=N, nx=(4,) * (N + 1), nu=(2,) * N + (0,),
                                ng=(4,) + (1,) * (N - 1) + (4,))  # x0, obstacle, goal
    assert sum(st.nx) + sum(st.nu) == nlp.w.numel()
    assert sum(st.nx[1:]) + sum(st.ng) == nlp.g.numel()
    q = nlp.options["qpsol_options"]
    assert (q["N"], q["nx"], q["nu"], q["ng"]) == (N, list(st.nx), list(st.nu), list(st.ng))
    # fatrop's structure, read off the layout's blocks, is the one checked on the sparsity
    assert ocp.build(MultipleShooting(N=N, integrator="euler"), "fatrop").stages == st
    assert ocp.build(MultipleShooting(N=N, integrator="euler"), "ipopt").stages is None


def test_layouts_hpipm_cannot_take_are_refused_by_name():
    x = [ca.SX.sym(f"x{k}") for k in range(3)]
    w = ca.vertcat(*x)
    stages, state = np.arange(3), np.ones(3, bool)
    # x0 -> x1 -> x2 is fine ...
    ok = structure_of(w, ca.vertcat(x[1] - 2 * x[0], x[2] - x[1]), stages, state, [0, 1])
    assert ok == StageStructure(N=2, nx=(1, 1, 1), nu=(0, 0, 0), ng=(0, 0, 0))
    # ... a row of stage 0 that reads stage 2 is not
    with pytest.raises(OCPDefinitionError, match="'link' couples stage 0"):
        structure_of(w, ca.vertcat(x[1] - x[0], x[2] - x[0], x[2] - x[1]), stages, state,
                     [0, 0, 1], ["gap 0", "link", "gap 1"])
    # nor a stage whose gap rows do not close its states one to one
    a, b = ca.SX.sym("a", 2), ca.SX.sym("b", 2)  # (a_k, b_k): the states of stage k
    with pytest.raises(OCPDefinitionError, match="one to one"):
        structure_of(ca.vertcat(a[0], b[0], a[1], b[1]),
                     ca.vertcat(a[1] + b[1] - a[0], b[1] - b[0]), [0, 0, 1, 1], np.ones(4, bool),
                     [0, 0])


def test_options_that_would_break_the_structure_are_refused():
    tr = MultipleShooting(N=5, integrator="euler")
    with pytest.raises(OptionError, match="'hpipm'"):
        p1_ocp().solve(tr, solver="sqp_hpipm", solver_options={"qpsol": "qrqp"})
    with pytest.raises(OptionError, match=r"\['N'\].*computed from the NLP"):
        p1_ocp().solve(tr, solver="sqp_hpipm", solver_options={"qpsol_options": {"N": 5}})
    with pytest.raises(OptionError, match="hpipm option"):
        p1_ocp().solve(tr, solver="sqp_hpipm", solver_options={"qpsol_options": {"tol": 1}})
    assert SOLVERS["sqp_hpipm"].stagewise and SOLVERS["sqp_hpipm"].real_time


def test_nan_mid_solve_is_a_named_failure():
    # sqrt(1.5 - pos^2): finite at the start, NaN once an iterate passes pos = 1.22
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(
        x["vel"], u["force"] + 0.1 * ca.sqrt(1.5 - x["pos"] ** 2)))
    ocp = OCP(m, 2.0)
    ocp.initial_state([0, 0])
    ocp.final_state([0.5, 0])
    ocp.minimize(running=lambda x, u: 0.01 * u["force"] ** 2 - 100 * x["pos"])
    sol = ocp.solve(MultipleShooting(N=10, integrator="euler"), solver="sqp_hpipm")
    assert not sol.success
    assert sol.status == "Invalid_Number_Detected"


def _regulator() -> OCP:
    ocp = OCP(DoubleIntegrator(a_max=1.0), horizon=1.0)
    ocp.minimize(running=lambda x, u: (x["x"] - 1.0) ** 2 + 0.1 * (u["ax"] ** 2 + u["ay"] ** 2))
    return ocp


def test_real_time_iterations_with_hpipm_take_qrqps_steps():
    tr = MultipleShooting(N=10)
    hp = MPC(_regulator(), tr, solver="sqp_hpipm", real_time=True)
    assert hp.nlp.options["qpsol"] == "hpipm" and hp.nlp.options["qpsol_options"]["N"] == 10
    qr = MPC(_regulator(), tr, solver="sqpmethod", real_time=True)
    x = np.array([0.0, 0.0, 0.5, 0.0])
    u_hp, u_qr, xs = [], [], []
    for k in range(12):  # closed loop on the model itself, sampled at the MPC's step
        t = k * hp.sampling_time
        u_hp.append(hp(t, x))
        u_qr.append(qr(t, x))
        xs.append(x.copy())
        x = x + hp.sampling_time * np.array([x[2], x[3], u_hp[-1][0], u_hp[-1][1]])
    # the same QPs, one solved by a Riccati interior point, one by an active set
    np.testing.assert_allclose(u_hp, u_qr, atol=1e-6)
    assert not hp.failures and not qr.failures
    assert abs(xs[-1][0] - 1.0) < abs(xs[0][0] - 1.0) - 0.3  # tracking x = 1


def test_unreadable_statistics_are_a_named_failure():
    from ocpkit._casadi.fastcall import UNREADABLE_STATUS, read_stats

    class Broken:
        def stats(self):
            raise RuntimeError("basic_string: construction from null is not valid")

    class Fine:
        def stats(self):
            return {"return_status": "Solve_Succeeded", "success": True}

    assert read_stats(Broken()) == {"return_status": UNREADABLE_STATUS, "success": False}
    assert read_stats(Fine())["success"] is True
    with pytest.raises(OptionError, match="elastic_mode"):
        p1_ocp().solve(MultipleShooting(N=5), solver="sqp_hpipm",
                       solver_options={"elastic_mode": True})


def test_a_stage_without_its_closing_rows_is_refused():
    x = ca.SX.sym("x", 3)
    with pytest.raises(OCPDefinitionError, match="0 rows close its interval for 1 states"):
        structure_of(x, ca.vertcat(x[2] - x[1]), [0, 1, 2], np.ones(3, bool), [1])
    with pytest.raises(OCPDefinitionError, match="do not come first \\(at 'gap 0'\\)"):
        structure_of(x, ca.vertcat(x[0], x[1] - x[0], x[2] - x[1]), [0, 1, 2], np.ones(3, bool),
                     [0, 0, 1], ["x0 bound", "gap 0", "gap 1"])
