"""The stage structure read off ocpkit's layout (`ocpkit.ocp.nlp.stages`) against CasADi's
detection from the Jacobian, and fatrop's solutions with either.
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench.reference import p1_ocp
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting
from ocpkit.ocp.nlp import builder as nlp_builder
from ocpkit.ocp.nlp import stages
from ocpkit.ocp.nlp.builder import NLPBuilder
from ocpkit.ocp.nlp.stages import (
    StageStructure,
    stage_structure,
    try_stage_structure,
    with_stage_structure,
)
from tests._small_problems import design_variable_ocp

pytestmark = pytest.mark.skipif(not ca.has_nlpsol("fatrop"), reason="no fatrop plugin")


LAYOUTS = {  # name: (ocp factory, transcription)
    "ms euler, free time, path": (lambda: p1_ocp(1.0), MultipleShooting(N=12, integrator="euler")),
    "ms rk4, fixed time": (lambda: p1_ocp(1.0, horizon=20.0), MultipleShooting(N=9)),
    "collocation radau 3": (lambda: p1_ocp(1.0), DirectCollocation(N=7)),
    "collocation legendre 2": (lambda: p1_ocp(1.0, horizon=20.0),
                               DirectCollocation(N=6, degree=2, scheme="legendre")),
    "design variable": (design_variable_ocp, MultipleShooting(N=8, integrator="rk4")),
}


def _layout(ocp: OCP, tr) -> tuple[list, list, dict, list[bool]]:
    spec = ocp._spec()
    b = NLPBuilder(spec.p)
    tr.transcribe(spec, b, stagewise=True)
    blocks, cblocks = b.stage_ordered()
    w = ca.vertcat(*[v.sym for v in blocks])
    g = ca.vertcat(*[c.expr for c in cblocks])
    eq = [bool(e) for e in np.concatenate([c.equality for c in cblocks])]
    return blocks, cblocks, {"x": w, "f": b.f, "g": g, "p": b.p}, eq


def _detected(problem: dict, eq: list[bool], options: dict) -> dict:
    """The structure CasADi's fatrop interface uses, read from its statistics."""
    opts = {"print_time": False, "equality": eq, "fatrop": {"print_level": 0, "max_iter": 1},
            **options}
    solver = ca.nlpsol("s", "fatrop", problem, opts)
    n = problem["x"].numel()
    np_ = problem["p"].numel()
    ineq = ~np.array(eq, dtype=bool)  # equality rows at 0, the others in [-1, 1]
    solver(x0=np.ones(n), lbg=-1.0 * ineq, ubg=1.0 * ineq, p=np.ones(np_))
    st = solver.stats()
    return {"N": st["N"], "nx": tuple(st["nx"]), "nu": tuple(st["nu"]), "ng": tuple(st["ng"])}


@pytest.mark.parametrize("name", list(LAYOUTS))
def test_structure_of_the_layout_is_what_casadi_detects(name):
    make, tr = LAYOUTS[name]
    blocks, cblocks, problem, eq = _layout(make(), tr)
    s = stage_structure(blocks, cblocks)
    assert s.N == tr.N
    assert s.n_variables == problem["x"].numel()
    assert s.n_constraints == problem["g"].numel()
    assert _detected(problem, eq, {"structure_detection": "auto"}) == {
        "N": s.N, "nx": s.nx, "nu": s.nu, "ng": s.ng}
    # and CasADi accepts it as the manual structure
    assert _detected(problem, eq, s.options())["nx"] == s.nx


def test_structure_counts_of_p1_multiple_shooting():
    # P1: 3 states + the final time per node, 2 controls per interval; stage 0 holds the
    # 3 initial states and the obstacle row, the last stage the obstacle row and 3 final states.
    blocks, cblocks, _, _ = _layout(p1_ocp(1.0), MultipleShooting(N=5, integrator="euler"))
    s = stage_structure(blocks, cblocks)
    assert s == StageStructure(N=5, nx=(4,) * 6, nu=(2,) * 5 + (0,), ng=(4, 1, 1, 1, 1, 4))


def test_priorities_agree_with_the_builder():
    assert stages._PRIO_CONTROL == nlp_builder.PRIO_CONTROL
    assert stages._PRIO_DYNAMICS == nlp_builder.PRIO_DYNAMICS
    assert nlp_builder.PRIO_STATE < nlp_builder.PRIO_TIME < nlp_builder.PRIO_CONTROL


def _block(stage, prio, n):
    return SimpleNamespace(sym=ca.SX.sym("v", n), expr=ca.SX.sym("g", n), stage=stage, prio=prio)


@pytest.mark.parametrize("blocks, cblocks, match", [
    ([_block(0, 0, 2), _block(0, 2, 1), _block(1, 0, 2)], [_block(0, 0, 1)],
     "expected 2, got 1"),
    ([_block(0, 2, 1), _block(0, 0, 2), _block(1, 0, 2)], [_block(0, 0, 2)],
     "states first"),
    ([_block(0, 0, 2), _block(2, 0, 2)], [_block(0, 0, 0)], "stage 1 has none"),
    ([_block(0, 0, 2), _block(1, 0, 2)], [_block(0, 2, 1), _block(0, 0, 2)],
     "gap-closing rows first"),
    ([], [], "at least one"),
])
def test_layouts_that_are_not_stage_wise_are_refused(blocks, cblocks, match):
    with pytest.raises(OCPDefinitionError, match=match):
        stage_structure(blocks, cblocks)
    # and the builder's options fall back to CasADi's detection
    assert try_stage_structure(blocks, cblocks) is None
    opts = with_stage_structure({"structure_detection": "manual"}, None)
    assert opts == {"structure_detection": "auto"}


@pytest.mark.parametrize("kwargs, match", [
    ({"N": 1, "nx": (1,), "nu": (1, 0), "ng": (0, 0)}, "`nx` must have N\\+1 = 2"),
    ({"N": 1, "nx": (1, 1), "nu": (1, -1), "ng": (0, 0)}, "`nu` must be >= 0"),
    ({"N": -1, "nx": (), "nu": (), "ng": ()}, "`N` must be an int"),
])
def test_bad_structures_are_refused(kwargs, match):
    with pytest.raises(OCPDefinitionError, match=match):
        StageStructure(**kwargs)


def test_options_left_alone_unless_manual_without_sizes():
    user = {"structure_detection": "manual", "N": 3, "nx": [1] * 4, "nu": [1] * 4, "ng": [0] * 4}
    s = StageStructure(N=1, nx=(2, 2), nu=(1, 0), ng=(0, 2))
    assert with_stage_structure(user, s) == user
    assert with_stage_structure({"structure_detection": "auto"}, s) == {
        "structure_detection": "auto"}
    assert with_stage_structure({"structure_detection": "manual"}, None) == {
        "structure_detection": "auto"}
    assert with_stage_structure({"structure_detection": "manual", "print_time": False}, s) == {
        "structure_detection": "manual", "print_time": False, "N": 1, "nx": [2, 2],
        "nu": [1, 0], "ng": [0, 2]}


@pytest.mark.parametrize("make, tr", [
    (lambda: p1_ocp(1.0), MultipleShooting(N=40, integrator="euler")),
    (lambda: p1_ocp(1.0), DirectCollocation(N=20)),
])
def test_fatrop_manual_and_auto_structure_reach_the_same_solution(make, tr):
    ocp = make()
    manual = ocp.solve(tr, solver="fatrop")
    nlp = ocp.build(tr, solver="fatrop")
    assert nlp.options["structure_detection"] == "manual"
    assert nlp.stages is not None and nlp.stages.N == tr.N
    assert nlp.stages.n_variables == nlp.maps.nw and nlp.stages.n_constraints == nlp.maps.ng
    assert ocp.build(tr, solver="ipopt").stages is None  # not laid out stage-wise
    auto = ocp.solve(tr, solver="fatrop", solver_options={"structure_detection": "auto"})
    assert manual.success and auto.success
    assert manual.stats.iterations == auto.stats.iterations
    assert abs(manual.cost - auto.cost) <= 1e-8 * max(1.0, abs(auto.cost))
    np.testing.assert_allclose(manual.x, auto.x, atol=1e-8)
    np.testing.assert_allclose(manual.u, auto.u, atol=1e-8)
    assert abs(manual.tf - auto.tf) <= 1e-8


def test_a_structure_casadi_refuses_falls_back_to_detection(monkeypatch):
    # a wrong structure (one state moved into the controls of every stage): CasADi's check
    # of the Jacobian against it fails, and the build detects the structure instead
    def wrong(blocks, cblocks):
        s = stage_structure(blocks, cblocks)
        return StageStructure(N=s.N, nx=tuple(n - 1 for n in s.nx),
                              nu=tuple(n + 1 for n in s.nu), ng=s.ng)

    monkeypatch.setattr(stages, "stage_structure", wrong)
    ocp = p1_ocp(1.0)
    tr = MultipleShooting(N=10, integrator="euler")
    nlp = ocp.build(tr, solver="fatrop")
    assert nlp.options["structure_detection"] == "auto" and "N" not in nlp.options
    assert nlp.stages is None  # not the structure CasADi works with
    sol = ocp.solve(tr, solver="fatrop")
    assert sol.success and sol.cost == pytest.approx(
        ocp.solve(tr, solver="ipopt").cost, rel=1e-6)


def test_the_users_own_structure_is_passed_as_it_is():
    blocks, cblocks, _, _ = _layout(p1_ocp(1.0), MultipleShooting(N=6, integrator="euler"))
    mine = stage_structure(blocks, cblocks).options()
    ocp = p1_ocp(1.0)
    nlp = ocp.build(MultipleShooting(N=6, integrator="euler"), solver="fatrop",
                    solver_options=mine)
    assert {k: nlp.options[k] for k in mine} == mine
