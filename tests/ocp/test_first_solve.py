"""What a first solve builds (issue 21: the first solve no slower than IPOPT's): the pick's
NLP only (the fallback's when the pick fails), no warm-start instance until a warm start
asks for it, and the NaN-safe cost assembled in one vector operation, the same graph as
term by term.
"""

from __future__ import annotations

import os

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench import problems
from ocpkit.ocp import MultipleShooting
from ocpkit.ocp.solvers.sanitize import SENTINEL, _summands, sanitized_problem
from tests._small_problems import fatrop_limited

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
    fatrop_limited(monkeypatch, 2)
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


# -- jit="auto": no key made while nothing of the NLP's name is in the cache ----------------
@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    """jit="auto" on, an empty private cache, every NLP compiled, `solver_key` counted,
    no compiler started (`launch` recorded instead).
    """
    from ocpkit._casadi import background
    from ocpkit._casadi import jit as jitmod
    from ocpkit.ocp.nlp import autojit

    if jitmod.find_compiler() is None:
        pytest.skip("no C compiler")
    folder = tmp_path / "jit"
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(folder))
    monkeypatch.setenv("OCPKIT_JIT", "on")
    monkeypatch.setattr(autojit, "MIN_VARIABLES", 0)
    keys, launches = [], []
    key = autojit.solver_key
    monkeypatch.setattr(autojit, "solver_key", lambda nlp: keys.append(1) or key(nlp))
    monkeypatch.setattr(background.BackgroundCompile, "_launch",
                        lambda self: launches.append(self.ref.name))
    monkeypatch.setattr(background.BackgroundCompile, "_stale", lambda self: False)  # "running"
    return folder, keys, launches


def _p1():
    from .conftest import build_p1

    return build_p1(1.0), MultipleShooting(N=8, integrator="euler")


def test_an_empty_cache_makes_no_key_until_the_launch(empty_cache):
    from ocpkit.ocp.nlp import autojit

    folder, keys, launches = empty_cache
    ocp, tr = _p1()
    first = ocp.solve(tr, solver="ipopt")
    nlp = ocp.build(tr, "ipopt")
    assert nlp.compiling.deferred and keys == []  # nothing of its name: no hash
    for _ in range(autojit.LAUNCH_AT - 2):
        again = ocp.solve(tr, solver="ipopt")
    assert keys == [] and launches == []
    ocp.solve(tr, solver="ipopt")  # the LAUNCH_AT-th solve: the key, then the compile
    assert keys == [1] and len(launches) == 1 and not nlp.compiling.deferred
    assert isinstance(nlp.source, dict)  # still interpreted (nothing compiled here)
    ref, _ = _p1()
    plain = ref.solve(tr, solver="ipopt", jit=False)
    for sol in (first, again):
        assert sol.stats.iterations == plain.stats.iterations
        np.testing.assert_allclose(sol.x, plain.x, rtol=0, atol=0)


def test_a_file_of_the_name_appearing_makes_the_key(empty_cache):
    folder, keys, launches = empty_cache
    ocp, tr = _p1()
    ocp.solve(tr, solver="ipopt")
    nlp = ocp.build(tr, "ipopt")
    assert nlp.compiling.deferred and keys == []
    (folder / f"{nlp.solver.name()}_0123.lock").write_text("0")  # another process's compile
    ocp.solve(tr, solver="ipopt")
    assert keys == [1] and not nlp.compiling.deferred and launches == []
    other, _ = _p1()  # a new NLP of the same name looks its key up at its first solve
    other.solve(tr, solver="ipopt")
    assert keys == [1, 1] and not other.build(tr, "ipopt").compiling.deferred


def test_asking_for_the_job_makes_the_key(empty_cache):
    folder, keys, launches = empty_cache
    ocp, tr = _p1()
    ocp.solve(tr, solver="ipopt")
    auto_jit = ocp.build(tr, "ipopt").compiling
    job = auto_jit.job
    assert keys == [1] and job is not None and job.forked == 0 and not auto_jit.deferred
    assert auto_jit.job is job  # made once


def test_the_folder_watch_lists_only_a_changed_folder(tmp_path, monkeypatch):
    from ocpkit._casadi import background

    folder = tmp_path / "c"
    folder.mkdir()
    watch = background.FolderWatch(folder, "ocp_ms")
    (folder / "other_ms_1.ref").write_text("x")  # another name's file
    assert not watch.seen()
    old = 1_000_000_000  # an old, unchanged folder: an os.stat, no listing
    os.utime(folder, ns=(old, old))
    assert not watch.seen()

    def no_listing(path):
        raise AssertionError("an unchanged folder is not listed again")

    monkeypatch.setattr(background.os, "scandir", no_listing)
    assert not watch.seen()
    monkeypatch.undo()
    (folder / "ocp_ms_abc.so").write_text("x")  # changes the folder's mtime
    assert watch.seen()


# -- the default guess's repair: violating nodes found by one mapped call -------------------
@pytest.mark.parametrize("name", ["p1-alpha1", "p3-plan"])
def test_the_nodes_to_repair_are_those_a_node_by_node_check_finds(name):
    from ocpkit.ocp.session.guess import _violating

    ocp = problems()[name].build()
    nlp = ocp.build(MultipleShooting(N=30), solver="ipopt")
    st = ocp.statement
    guess = st.default_guess()
    s, v = ca.SX.sym("s"), st.variable_symbol
    x, u = st.state_symbol, st.control_symbol
    g = ca.substitute(nlp.spec.path(x, u, s * guess.tf, nlp.spec.p, v), v,
                      ca.DM(st.variable_guess))
    p = ca.vertcat(nlp.spec.p, s)
    jac = ca.Function("Gx", [x, u, p], [g, ca.jacobian(g, x)])
    tau = nlp.node_tau
    xs, us, pv = guess.X(tau), guess.U(tau), st.parameter_values
    lb, ub = nlp.spec.path_lb, nlp.spec.path_ub
    loop = []
    for k in range(1, len(tau) - 1):  # the reference: node by node
        gv = np.asarray(jac(xs[k], us[min(k, len(us) - 1)], np.append(pv, tau[k]))[0]).ravel()
        if np.any(np.abs(np.clip(gv, lb, ub) - gv) > 1e-9):
            loop.append(k)
    assert loop  # the straight line crosses an obstacle
    assert _violating(jac, xs, us, pv, lb, ub, tau, True) == loop
