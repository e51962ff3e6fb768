"""`ocpkit solve` for any problem (issue 24): every library problem by name, and MODULE:ATTR
naming an OCP, a Problem or a callable returning one, written in the test's own folder.
"""

from __future__ import annotations

import json
import textwrap

import pytest

from ocpkit.bench.problems import problems
from ocpkit.cli import main

LIBRARY = problems()

USER_MODULE = textwrap.dedent('''
    """x'' = u from rest at 0 to rest at 1 in 1 s, min int u^2: the cubic 3t^2 - 2t^3, cost 12."""
    from ocpkit.bench.problem import Problem, Reference
    from ocpkit.dynamics import Model
    from ocpkit.ocp import OCP


    def make():
        di = Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]])
        ocp = OCP(di, horizon=1.0)
        ocp.initial_state([0.0, 0.0])
        ocp.final_state([1.0, 0.0])
        ocp.bound_control("u", -8.0, 8.0)
        ocp.minimize(running=lambda x, u: u["u"] ** 2)
        return ocp


    statement = make()
    problem = Problem("cubic", "a cubic", make, (Reference(12.0, source="analytic"),))
    not_a_problem = 3.0


    def broken():
        raise RuntimeError("no model today")
''')


def _json(argv, capsys):
    code = main([*argv, "--json"])
    return code, json.loads(capsys.readouterr().out)


def _library_case(name):
    """The command line for a library problem and the objective it must print."""
    p = LIBRARY[name]
    exact = [r for r in p.references if r.transcription is None]
    if exact and "needs-refinement" not in p.features:
        return ["--method", "dc", "--N", "10"], exact[0].objective, 2e-3
    if exact:  # a boundary layer: only a refined mesh reaches the optimum
        return ["--method", "dc", "--N", "10", "--refine", "1e-6"], exact[0].objective, 1e-4
    spec = dict(p.references[0].transcription)  # the spec's P1/P3: Euler, N = 50
    argv = ["--method", spec["method"], "--N", str(spec["N"]), "--integrator",
            spec["integrator"]]
    return argv, [r.objective for r in p.references], 1e-5


@pytest.mark.parametrize("name", list(LIBRARY))
def test_every_library_problem_solves_by_name(name, capsys):
    argv, objective, rel = _library_case(name)
    code, out = _json(["solve", name, *argv], capsys)
    assert code == 0 and out["success"] is True and out["problem"] == name
    wanted = objective if isinstance(objective, list) else [objective]
    assert min(abs(out["cost"] - o) / abs(o) for o in wanted) <= rel, (out["cost"], wanted)
    assert isinstance(out["verdict"]["accurate"], bool)


def test_a_user_problem_by_module_and_attribute(tmp_path, monkeypatch, capsys):
    (tmp_path / "user_cubic.py").write_text(USER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    for attr in ("make", "statement", "problem"):
        code, out = _json(["solve", f"user_cubic:{attr}", "--method", "dc", "--N", "4"], capsys)
        assert code == 0 and out["cost"] == pytest.approx(12.0, rel=1e-8)
        assert out["verdict"]["accurate"] is True and out["N"] == 4
    figure = tmp_path / "fig" / "cubic.png"
    assert main(["solve", "user_cubic:make", "--N", "8", "--solver", "ipopt",
                 "--plot", str(figure)]) == 0
    text = capsys.readouterr().out
    first = text.splitlines()[0]
    # MS-RK4 (the default): with u constant on an interval, x is a quadratic there, which
    # RK4 integrates exactly, so the re-simulation agrees with the plan.
    assert first == "user_cubic:make: converged (Solve_Succeeded); plan accurate by re-simulation"
    assert "verdict     plan accurate by re-simulation (cvodes)" in text
    assert f"figure      {figure}" in text and figure.stat().st_size > 10_000


def test_a_trajectory_by_name_prints_its_phases(capsys):
    assert main(["solve", "brachistochrone-2phase", "--method", "dc", "--N", "8"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].startswith("brachistochrone-2phase: converged (")
    assert "  phase 0     t0=0 s" in out and "  phase 1     t0=" in out
    assert "verdict     plan accurate by re-simulation (cvodes)" in out


@pytest.mark.parametrize("item, message", [
    ("user_cubic:missing", "module 'user_cubic' has no attribute 'missing'"),
    ("no_such_module_24:make", "cannot import module 'no_such_module_24'"),
    ("user_cubic:not_a_problem", "must name an OCP, a Trajectory, a Problem or a callable "
                                 "returning one, got float"),
    ("user_cubic:broken", "calling user_cubic:broken raised RuntimeError: no model today"),
    ("block-mov", "did you mean 'block-move'"),
    (":make", "must be MODULE:ATTR"),
])
def test_a_problem_that_cannot_be_loaded_is_named(item, message, tmp_path, monkeypatch,
                                                   capsys):
    (tmp_path / "user_cubic.py").write_text(USER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["solve", item]) == 2
    assert message in capsys.readouterr().err


def test_refine_applies_to_one_ocp_only(capsys):
    assert main(["solve", "brachistochrone-2phase", "--refine", "1e-6"]) == 2
    assert "`--refine` refines one OCP's mesh" in capsys.readouterr().err


def test_no_resim_skips_the_verdict_of_a_trajectory(capsys):
    code, out = _json(["solve", "brachistochrone-2phase", "--method", "dc", "--N", "8",
                       "--no-resim"], capsys)
    assert code == 0 and "verdict" not in out and len(out["phases"]) == 2
    # the two phases together take the single-phase optimum's time (dymos: 1.8016 s)
    assert out["tf"] == pytest.approx(LIBRARY["brachistochrone-2phase"].references[0].tf,
                                      rel=1e-4)
    assert main(["solve", "brachistochrone-2phase", "--method", "dc", "--N", "8",
                 "--no-resim"]) == 0
    text = capsys.readouterr().out
    assert "verdict" not in text and "  phase 1     t0=" in text
