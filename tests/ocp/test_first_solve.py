"""What a first solve builds (issue 21: the first solve no slower than IPOPT's): the pick's
NLP only (the fallback's when the pick fails), no warm-start instance until a warm start
asks for it, and the NaN-safe cost assembled in one vector operation, the same graph as
term by term.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench import problems
from ocpkit.ocp import MultipleShooting
from ocpkit.ocp.solvers import auto
from ocpkit.ocp.solvers.registry import SOLVERS
from ocpkit.ocp.solvers.sanitize import SENTINEL, _summands, sanitized_problem

FATROP_OK = ca.has_nlpsol("fatrop")


def _bryson():
    return problems()["bryson-denham"].build(), MultipleShooting(N=20)


def _built_solvers(ocp) -> list[str]:
    return sorted(nlp.preset.name for nlp in ocp._builds.full.values())


@pytest.mark.skipif(not FATROP_OK, reason="fatrop not in this CasADi")
def test_a_first_solve_builds_the_pick_only_and_no_warm_instance():
    ocp, tr = _bryson()
    sol = ocp.solve(tr)
    assert sol.success and sol.stats.solver == "fatrop"
    assert _built_solvers(ocp) == ["fatrop"] and ocp.n_builds == 1  # no fallback built
    nlp = ocp.build(tr)
    assert nlp._warm is None  # not built by the first solve
    again = ocp.solve(tr, guess=sol)  # a warm start builds it, once
    assert nlp._warm is not None and ocp.n_builds == 1
    assert again.success and again.stats.iterations < sol.stats.iterations
    assert abs(again.cost - sol.cost) <= 1e-7 * max(1.0, abs(sol.cost))
    warm = nlp._warm
    ocp.solve(tr, guess=again)
    assert nlp._warm is warm


def test_a_warm_start_built_on_demand_matches_a_fresh_ocps():
    """IPOPT: the warm instance made at the first warm start solves as one made up front."""
    ocp, tr = _bryson()
    sol = ocp.solve(tr, solver="ipopt")
    assert ocp.build(tr, "ipopt")._warm is None
    warm = ocp.solve(tr, solver="ipopt", guess=sol)
    other, _ = _bryson()
    nlp = other.build(tr, "ipopt")
    nlp.warm_solver()  # made before any solve, as the build used to
    ref = other.solve(tr, solver="ipopt", guess=other.solve(tr, solver="ipopt"))
    assert warm.stats.iterations == ref.stats.iterations
    np.testing.assert_allclose(warm.x, ref.x, rtol=0, atol=1e-12)


@pytest.mark.skipif(not FATROP_OK, reason="fatrop not in this CasADi")
def test_the_fallback_is_built_when_the_pick_fails_and_solves_right(monkeypatch):
    tiny = replace(SOLVERS["fatrop"], name="fatrop_2it",
                   defaults={**SOLVERS["fatrop"].defaults,
                             "fatrop": {**SOLVERS["fatrop"].defaults["fatrop"], "max_iter": 2}})
    monkeypatch.setattr(auto, "SOLVERS", {**SOLVERS, "fatrop": tiny})
    monkeypatch.setattr(auto, "RULES", {**auto.RULES, "stage-wise": ("fatrop", "ipopt")})
    ocp, tr = _bryson()
    sol = ocp.solve(tr)
    assert sol.success and sol.stats.solver == "ipopt"
    assert _built_solvers(ocp) == ["fatrop_2it", "ipopt"]
    ref, _ = _bryson()
    ipopt = ref.solve(tr, solver="ipopt")
    assert sol.stats.iterations == ipopt.stats.iterations
    np.testing.assert_allclose(sol.x, ipopt.x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["bryson-denham", "p1-alpha1", "hull"])
def test_the_nan_safe_cost_is_the_same_graph_as_term_by_term(name):
    nlp = problems()[name].build().build(MultipleShooting(N=10), solver="ipopt")
    terms = _summands(nlp.f)
    assert len(terms) > 1

    def safe(t):  # the reference: one if_else per term, summed in order
        return ca.if_else(ca.fabs(t) < ca.inf, t, SENTINEL)

    ref = safe(terms[0])
    for t in terms[1:]:
        ref = ref + safe(t)
    got = sanitized_problem({"x": nlp.w, "f": nlp.f, "g": nlp.g, "p": nlp.p})["f"]
    f_ref = ca.Function("f", [nlp.w, nlp.p], [ref])
    f_got = ca.Function("f", [nlp.w, nlp.p], [got])
    assert f_got.serialize() == f_ref.serialize()
    w = np.random.default_rng(0).normal(size=nlp.w.numel())
    assert float(f_got(w, np.ones(nlp.p.numel()))) == float(f_ref(w, np.ones(nlp.p.numel())))
