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


# -- the convexified Hessian (issue 21: CasADi's eigenvalue iteration stalls on some blocks) --

def _block_matrix(rng: np.random.Generator, sizes: tuple[int, ...]) -> tuple[np.ndarray, list]:
    """A symmetric matrix of dense indefinite blocks of `sizes`, its variables shuffled."""
    n = sum(sizes)
    perm = rng.permutation(n)
    H, blocks, at = np.zeros((n, n)), [], 0
    for m in sizes:
        idx = np.sort(perm[at:at + m])
        B = rng.standard_normal((m, m))
        H[np.ix_(idx, idx)] = B + B.T
        blocks.append(idx)
        at += m
    return H, blocks


def _convexify_dense(H: np.ndarray, **kw) -> tuple[np.ndarray, ca.Sparsity]:
    from ocpkit.ocp.solvers.convexify import BlockConvexify

    Hs = ca.sparsify(ca.DM(H))  # the structural zeros of `H`: its zero entries
    cb = BlockConvexify("cvx", Hs.sparsity(), **kw)
    out = np.asarray(cb(Hs.nonzeros())).reshape(-1)
    return np.array(ca.DM(cb.out_sparsity, out)), cb.out_sparsity


def test_block_convexification_clips_each_blocks_spectrum():
    rng = np.random.default_rng(7)
    H, blocks = _block_matrix(rng, (1, 3, 5, 5, 2))
    H[blocks[1][0], blocks[1][0]] = 0.0  # a zero inside a block: the block is dense after
    big = blocks[3]  # diagonally dominant: kept as it is (Gershgorin), no eigendecomposition
    H[np.ix_(big, big)] += 20.0 * np.eye(big.size)
    C, sp = _convexify_dense(H, margin=1e-3)
    np.testing.assert_allclose(C, C.T, atol=1e-13)
    for idx in blocks:
        rest = np.setdiff1d(np.arange(H.shape[0]), idx)
        assert not C[np.ix_(idx, rest)].any()  # no coupling between blocks
        lam_in = np.linalg.eigvalsh(H[np.ix_(idx, idx)])
        lam_out = np.linalg.eigvalsh(C[np.ix_(idx, idx)])
        np.testing.assert_allclose(lam_out, np.sort(np.maximum(lam_in, 1e-3)), atol=1e-12)
        # eigen-clip only adds curvature: C - H is positive semidefinite on the block
        assert np.linalg.eigvalsh(C[np.ix_(idx, idx)] - H[np.ix_(idx, idx)]).min() > -1e-12
    # the block-dense pattern of CasADi's own convexification (HPIPM keeps its stages)
    Hm = ca.MX.sym("H", ca.sparsify(ca.DM(H)).sparsity())
    assert sp == ca.convexify(Hm, {"strategy": "eigen-clip"}).sparsity()
    # where CasADi's eigenvalue iteration converges, the same numbers
    ref = ca.Function("c", [Hm], [ca.convexify(Hm, {"strategy": "eigen-clip", "margin": 1e-3})])
    np.testing.assert_allclose(C, np.array(ref(ca.sparsify(ca.DM(H)))), atol=1e-10)


def test_block_convexification_of_p3s_stalling_block():
    # a stage block of the P3 plan at its first SQP iterate (N = 50 RK4): a +-0.022
    # eigenvalue pair beside round-off entries; CasADi's symmetric QR deflates an inner
    # off-diagonal, then iterates the top pair with the bottom block's shift (~0), which
    # converges by 0.0216 / 0.0219 a step: 1876 steps, no status at max_iter_eig = 1000
    B = np.zeros((7, 7))
    B[4, :] = B[:, 4] = [-3.113e-07, -2.160e-02, 7.174e-04, 2.107e-03, -2.675e-04, 1.073e-03,
                         6.434e-04]
    B[2, 2], B[5, 5], B[6, 6], B[3, 3] = 8.199e-15, 4.263e-16, 4.263e-16, 1.242e-46
    B[2, 3] = B[3, 2] = 8.739e-31
    B[2, 5] = B[5, 2] = B[2, 6] = B[6, 2] = 2.937e-19
    C, _ = _convexify_dense(B, margin=1e-7)
    lam = np.linalg.eigvalsh(B)
    np.testing.assert_allclose(np.linalg.eigvalsh(C), np.sort(np.maximum(lam, 1e-7)),
                               atol=1e-15)
    assert lam.min() < -0.02 and np.linalg.eigvalsh(C).min() == pytest.approx(1e-7, rel=1e-6)
    R, _ = _convexify_dense(B, margin=1e-7, reflect=True)  # "eigen-reflect": |lambda|
    np.testing.assert_allclose(np.linalg.eigvalsh(R), np.sort(np.maximum(np.abs(lam), 1e-7)),
                               atol=1e-15)
    B[4, 4] = np.nan
    N, _ = _convexify_dense(B)  # not finite in, NaN out (the QP then fails by name)
    assert np.isnan(N[4, 4])


def test_collocation_of_p1_reaches_ipopts_optimum():
    # CasADi's eigenvalue convexification stopped this one at its first iterate without a
    # status (Stopped_Without_Status); ocpkit's converges to IPOPT's optimum
    from ocpkit.ocp import DirectCollocation

    tr = DirectCollocation(N=20, scheme="radau", degree=3)
    ref = p1_ocp(1.0).solve(tr)
    sol = p1_ocp(1.0).solve(tr, solver="sqp_hpipm")
    assert ref.success and sol.success and sol.stats.solver == "sqp_hpipm"
    assert sol.cost == pytest.approx(ref.cost, rel=1e-6)
    assert sol.tf == pytest.approx(ref.tf, rel=1e-5)
    np.testing.assert_allclose(sol.x, ref.x, atol=1e-4)
    assert sol.stats.max_violation < 1e-8 and sol.stats.iterations <= 15
    nlp = p1_ocp(1.0).build(tr, "sqp_hpipm")
    assert nlp.options["convexify_strategy"] == "none" and "hess_lag" in nlp.options


def _p3_case():
    from ocpkit.bench import make_transcription, normalize_spec, problems

    prob = problems()["p3-plan"]
    spec = normalize_spec({"method": "ms", "integrator": "rk4", "N": 50})
    return prob, make_transcription(spec), prob.initial_guess(spec)


def test_p3_iterates_past_the_block_that_stalled_casadi():
    # from the library's guess CasADi's convexification gave up at the first iterate
    # (0 iterations, Stopped_Without_Status); now each iteration gets its convex Hessian
    prob, tr, guess = _p3_case()
    sol = prob.build().solve(tr, solver="sqp_hpipm", guess=guess,
                             solver_options={"max_iter": 3})
    assert sol.stats.iterations == 3 and sol.status == "Maximum_Iterations_Exceeded"
    assert np.isfinite(sol.cost) and np.all(np.isfinite(sol.x))


def test_p3_reaches_ipopts_optimum_from_a_nearby_plan():
    # IPOPT's plan with its time stretched by 30 % (no multipliers): the same optimum
    prob, tr, guess = _p3_case()
    ref = prob.build().solve(tr, solver="ipopt", guess=guess)
    tf = 1.3 * ref.tf
    start = {"tf": tf,
             "x": lambda t: [np.interp(t / tf * ref.tf, ref.t, c) for c in ref.x.T],
             "u": lambda t: [np.interp(t / tf * ref.tf, ref.t[:-1], c) for c in ref.u.T]}
    sol = prob.build().solve(tr, solver="sqp_hpipm", guess=start)
    assert ref.success and sol.success
    assert sol.cost == pytest.approx(ref.cost, rel=1e-6)
    np.testing.assert_allclose(sol.x, ref.x, atol=1e-3)


def test_the_callback_hessian_is_left_out_of_generated_code():
    from ocpkit._casadi.jit import calls_callback, generated_code

    nlp = _lq().build(MultipleShooting(N=5, integrator="rk4"), "sqp_hpipm")
    hess = nlp.solver.get_function("nlp_hess_l")
    assert calls_callback(hess) and not calls_callback(nlp.solver.get_function("nlp_jac_fg"))
    code = generated_code(nlp.solver, "lq")
    assert b"#error" not in code and b"nlp_jac_fg" in code


def test_the_exact_hessian_converges_on_p3s_first_mpc_plan():
    # the MPC's OCP at its first step: eigen-clip changes the indefinite Hessian at the
    # solution (the obstacle's multiplier) and crawls linearly; HPIPM takes the exact one
    # ("none", which CasADi documents as 'NONE' and reads lowercase) and SQP converges
    from ocpkit.bench.mpc_reference import MPC_N, P3_MPC_GUESS, p3_mpc_ocp
    from ocpkit.bench.reference import P3_START

    ocp = p3_mpc_ocp()
    ocp.initial_state(P3_START)
    tr = MultipleShooting(N=MPC_N, integrator="rk4")
    ref = ocp.solve(tr, solver="ipopt", guess=P3_MPC_GUESS)
    sol = ocp.solve(tr, solver="sqp_hpipm", guess=P3_MPC_GUESS,
                    solver_options={"convexify_strategy": "none"})
    assert ref.success and sol.success and sol.stats.iterations < 60
    assert sol.cost == pytest.approx(ref.cost, rel=1e-6)
    clipped = ocp.solve(tr, solver="sqp_hpipm", guess=P3_MPC_GUESS,
                        solver_options={"max_iter": 60})
    assert not clipped.success  # linear convergence: not there in 60 iterations
    with pytest.raises(OptionError, match="'none', 'regularize'"):
        ocp.solve(tr, solver="sqp_hpipm", solver_options={"convexify_strategy": "NONE"})


def test_real_time_iterations_keep_the_eigenvalue_convexification_asked_for():
    # ocpkit's eigen-clip leaves convexify_strategy="none" in the built options; the MPC's
    # real-time steps must still be convexified ones (sqpmethod with ocpkit's Hessian),
    # not the unconvexified `RealTimeIteration` that "none" would otherwise select
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]),
              control_bounds={"force": (-1.0, 1.0)})
    o = OCP(m, 2.0)
    o.initial_state([0.0, 0.0])
    o.minimize(running=lambda x, u: (x["pos"] - 1) ** 2 + 0.1 * u["force"] ** 2)
    eig = MPC(o, MultipleShooting(N=10), solver="sqp_hpipm", real_time=True,
              solver_options={"convexify_strategy": "eigen-clip"})
    reg = MPC(o, MultipleShooting(N=10), solver="sqp_hpipm", real_time=True)
    assert eig._warm is not None  # sqpmethod's own step, with the convexified Hessian
    assert reg._warm is None  # RealTimeIteration (its Gershgorin shift)
    x = np.array([0.0, 0.0])
    for t in (0.0, 0.1, 0.2):
        ue, ur = eig(t, x), reg(t, x)
        assert np.all(np.abs(ue) <= 1.0 + 1e-9) and np.all(np.abs(ur) <= 1.0 + 1e-9)
    assert eig.stats[-1].solver == "sqp_hpipm"
