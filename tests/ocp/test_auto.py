"""``solver="auto"``: the pick per problem class, the IPOPT fallback, the stats fields, and
the same optimum as IPOPT on every bench-library problem.
"""

from dataclasses import replace

import numpy as np
import pytest

from ocpkit.bench import get_problem, make_transcription, parse_method, problems
from ocpkit.controllers import MPC
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import (
    OCP,
    SOLVERS,
    DirectCollocation,
    FreeTime,
    MultipleShooting,
    SingleShooting,
    Trajectory,
)
from ocpkit.ocp.session import auto as session_auto
from ocpkit.ocp.solvers import auto
from ocpkit.ocp.solvers.auto import Choice, Structure, choose, classify
from tests._small_problems import fatrop_limited

FATROP_OK = SOLVERS["fatrop"].available()


def _bryson(N=30):
    """Bryson-Denham: fixed time, a state bound; the continuous optimum 40/9."""
    return get_problem("bryson-denham").build(), DirectCollocation(N=N)


# -- the rule -------------------------------------------------------------------------------
@pytest.mark.parametrize("structure, cls", [
    (Structure(stagewise_capable=False, free_time=True), "not stage-wise"),
    (Structure(phases=2, free_time=True, N=40), "phases"),
    (Structure(free_time=True, N=50), "free time"),
    (Structure(replans=True, N=20), "re-plans"),
    (Structure(dae=True, N=20), "DAE"),
    (Structure(N=auto.LARGE_N + 1), "large"),
    (Structure(N=auto.LARGE_N), "stage-wise"),
])
def test_classes_and_their_first_candidate(structure, cls):
    assert classify(structure) == cls
    choice = choose(structure)
    want = next(n for n in auto.RULES[cls] if SOLVERS[n].available())
    assert choice.solver is SOLVERS[want]
    assert choice.reason.startswith("auto: ") and choice.reason.endswith(f"-> {want}")
    # IPOPT solves again what another pick fails; none after IPOPT itself
    assert choice.fallback is (None if want == auto.FALLBACK else SOLVERS[auto.FALLBACK])


def test_every_rule_names_registered_solvers_and_ends_in_the_fallback():
    for cls, names in auto.RULES.items():
        assert names and all(n in SOLVERS for n in names), cls
        assert names[-1] == auto.FALLBACK, cls
        assert cls in auto.REASONS


def test_options_a_candidate_rejects_pass_it_over():
    fixed = Structure(N=50)
    # a bare IPOPT option name: fatrop takes no bare plugin names
    assert choose(fixed, {"mu_strategy": "adaptive"}).solver is SOLVERS["ipopt"]
    assert choose(fixed, {"ipopt.tol": 1e-6}).solver is SOLVERS["ipopt"]
    if FATROP_OK:  # options of fatrop's own: fatrop, and no fallback (IPOPT rejects them)
        got = choose(fixed, {"fatrop.tol": 1e-6})
        assert got.solver is SOLVERS["fatrop"] and got.fallback is None


def test_needs_pick_a_solver_that_has_them():
    fixed = Structure(N=50)
    assert choose(replace(fixed, needs=("time_option",))).solver is SOLVERS["ipopt"]
    for need in ("real_time", "codegen_options"):
        got = choose(replace(fixed, needs=(need,)))
        assert getattr(got.solver, need) not in (None, False), need
        assert got.fallback is None


# -- solves ---------------------------------------------------------------------------------
def test_explicit_solver_is_requested_and_auto_says_why():
    ocp, tr = _bryson()
    explicit = ocp.solve(tr, solver="ipopt")
    assert explicit.stats.solver_choice == "requested" and explicit.stats.solver == "ipopt"
    sol = ocp.solve(tr)
    assert sol.success
    assert sol.stats.solver_choice.startswith("auto: a fixed-time stage-wise NLP")
    assert sol.stats.solver == choose(Structure(N=30)).solver.name
    assert sol.cost == pytest.approx(explicit.cost, rel=1e-6)
    assert sol.cost == pytest.approx(40 / 9, rel=1e-3)  # the library reference, 4.444


def test_free_time_and_single_shooting_go_to_ipopt(p1):
    sol = p1.solve(MultipleShooting(N=30))
    assert sol.stats.solver == "ipopt" and "free final time" in sol.stats.solver_choice
    ss = p1.solve(SingleShooting(N=20))
    assert ss.stats.solver == "ipopt" and "no stage-wise NLP" in ss.stats.solver_choice
    # the same result as asking for IPOPT
    assert sol.cost == p1.solve(MultipleShooting(N=30), solver="ipopt").cost


def test_build_auto_builds_the_pick():
    ocp, tr = _bryson()
    nlp = ocp.build(tr)
    assert nlp.preset is choose(Structure(N=30)).solver
    assert ocp.build(tr, "auto") is nlp  # the choice is kept: no second build


@pytest.mark.skipif(not FATROP_OK, reason="fatrop not in this CasADi")
def test_failure_falls_back_to_ipopt_from_the_same_start(monkeypatch):
    """fatrop with a budget of 2 iterations stops at its limit: IPOPT solves again."""
    tiny = fatrop_limited(monkeypatch, 2)
    ocp, tr = _bryson()
    limited = ocp.solve(tr, solver=tiny)
    assert not limited.success and limited.status == "Maximum_Iterations_Exceeded"
    sol = ocp.solve(tr)
    assert sol.success and sol.stats.solver == "ipopt"
    assert f"fatrop_2it failed (status {limited.status})" in sol.stats.solver_choice
    assert sol.stats.solver_choice.endswith("fell back to ipopt")
    ipopt = ocp.solve(tr, solver="ipopt")  # the same start: the same iterations, same optimum
    assert sol.stats.iterations == ipopt.stats.iterations
    np.testing.assert_allclose(sol.x, ipopt.x, rtol=0, atol=1e-12)


def test_a_pick_that_cannot_take_the_problem_falls_back():
    calls = []

    def solve(solver):
        calls.append(solver.name)
        if solver is SOLVERS["sqpmethod"]:
            raise OCPDefinitionError("sqpmethod cannot take it")
        return _Result()

    got = session_auto.with_fallback(
        solve, Choice(SOLVERS["sqpmethod"], "auto: test", SOLVERS["ipopt"]))
    assert calls == ["sqpmethod", "ipopt"]
    assert got.stats.solver_choice == ("auto: test; sqpmethod cannot take it "
                                       "(OCPDefinitionError: sqpmethod cannot take it); "
                                       "fell back to ipopt")
    with pytest.raises(OCPDefinitionError):  # no fallback: the error is the user's
        session_auto.with_fallback(solve, Choice(SOLVERS["sqpmethod"], "auto: test", None))


class _Stats:
    solver_choice = ""


class _Result:
    success = True
    status = "Solve_Succeeded"

    def __init__(self):
        self.stats = _Stats()


def test_mpc_keeps_the_pick_for_its_settings():
    ocp = OCP(get_problem("block-move").build().model, horizon=2.0)
    ocp.minimize(running=lambda x, u: sum(u[n] ** 2 for n in ocp.model.control_names)
                 + sum(x[n] ** 2 for n in ocp.model.state_names))
    tr = MultipleShooting(N=10)
    mpc = MPC(ocp, tr)
    assert mpc.nlp.preset is choose(Structure(N=10, replans=True)).solver
    assert mpc.solver_choice.startswith("auto: ")
    u = mpc(0.0, np.ones(ocp.model.nx))
    assert mpc.plan.success and mpc.plan.stats.solver_choice == mpc.solver_choice
    ref = MPC(ocp, tr, solver="ipopt")
    np.testing.assert_allclose(u, ref(0.0, np.ones(ocp.model.nx)), atol=1e-6)
    assert ref.solver_choice == "requested"
    timed = MPC(ocp, tr, max_time=1.0)  # a wall-time budget: a solver that has one
    assert timed.nlp.preset.time_option is not None


@pytest.mark.skipif(not FATROP_OK, reason="fatrop not in this CasADi")
def test_trajectory_auto_reaches_ipopts_optimum():
    traj = get_problem("brachistochrone-2phase").build()
    assert isinstance(traj, Trajectory)
    tr = MultipleShooting(N=20, integrator="rk4")
    sol = traj.solve(tr)
    ref = traj.solve(tr, solver="ipopt")
    assert sol.success and ref.stats.solver_choice == "requested"
    assert sol.stats.solver_choice.startswith("auto: a multi-phase trajectory")
    assert sol.cost <= ref.cost * (1 + 1e-6)


def test_free_time_horizon_counts_as_free():
    ocp = OCP(get_problem("block-move").build().model, horizon=FreeTime(1.0))
    got = session_auto.structure(ocp.statement, MultipleShooting(N=5))
    assert got.free_time and got.N == 5 and got.stagewise_capable and not got.dae
    dae = get_problem("dae-index1").build()
    assert session_auto.structure(dae.statement, MultipleShooting(N=5)).dae
    assert dae.solve(MultipleShooting(N=10)).stats.solver == "ipopt"


# -- the bench library ----------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", list(problems()))
@pytest.mark.parametrize("method", ["ms-rk4", "dc-radau3"])
def test_auto_reaches_ipopts_optimum_on_the_bench_library(name, method):
    """The auto path reaches IPOPT's optimum to 1e-6 relative, or a better one."""
    problem = get_problem(name)
    spec = {**parse_method(method), "N": 50}
    tr = make_transcription(spec)
    guess = problem.initial_guess(spec)
    ref = problem.build().solve(tr, solver="ipopt", guess=guess)
    sol = problem.build().solve(tr, guess=guess)
    assert ref.success and sol.success, (ref.status, sol.status, sol.stats.solver_choice)
    assert sol.cost <= ref.cost + 1e-6 * max(1.0, abs(ref.cost)), sol.stats.solver_choice


@pytest.mark.slow
@pytest.mark.skipif(not FATROP_OK, reason="fatrop not in this CasADi")
@pytest.mark.parametrize("options", [None, {"fatrop.mu_init": 1e-2}])
def test_free_time_stays_ipopt_while_fatrop_loses_a_library_case(options):
    """The evidence of the free-time row (`benchmarks/free_time.py`): fatrop, with ocpkit's
    defaults and with a smaller initial barrier parameter, ends at a worse local optimum
    than IPOPT on the P3 plan under dc-radau3 at N = 50, a case of the library test above
    (11.2779 against 11.2634). Should fatrop reach IPOPT's optimum there, measure again.
    """
    assert auto.RULES["free time"] == (auto.FALLBACK,)
    problem = get_problem("p3-plan")
    spec = {**parse_method("dc-radau3"), "N": 50}
    tr = make_transcription(spec)
    guess = problem.initial_guess(spec)
    ref = problem.build().solve(tr, solver="ipopt", guess=guess)
    got = problem.build().solve(tr, solver="fatrop", guess=guess, solver_options=options)
    assert ref.success and got.success, (ref.status, got.status)
    assert got.cost > ref.cost + 1e-4 * abs(ref.cost), (got.cost, ref.cost)


@pytest.mark.skipif(not FATROP_OK, reason="fatrop not in this CasADi")
def test_a_pick_whose_build_raises_falls_back_and_is_not_tried_again():
    """fatrop's structure detection rejects collocation with path rows at the nodes only."""
    from ocpkit.dynamics import Model

    model = Model(["pos", "vel"], ["u"], lambda x, u, p: [x["vel"], u["u"]], name="dint")
    ocp = OCP(model, horizon=2.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([0.5, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    ocp.subject_to_path(lambda x, u: u["u"] + 0.5 * x["vel"] <= 0.6)
    tr = DirectCollocation(N=10, degree=3, path_at="nodes")
    with pytest.raises(RuntimeError):
        ocp.build(tr, "fatrop")
    sol = ocp.solve(tr)
    assert sol.success and sol.stats.solver == "ipopt"
    assert "fatrop cannot take it (RuntimeError" in sol.stats.solver_choice
    assert sol.cost == ocp.solve(tr, solver="ipopt").cost
    kept = session_auto.resolve(ocp.statement, ocp._builds.choices, tr, None)
    assert kept.solver is SOLVERS["ipopt"] and kept.fallback is None
    assert ocp.solve(tr).stats.solver_choice == sol.stats.solver_choice
    assert ocp.build(tr).preset is SOLVERS["ipopt"]
