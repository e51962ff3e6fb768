"""The re-simulation verdict: the homework's P3 plan is called inaccurate, with its numbers;
an accurate plan is not; `ocpkit solve` prints it and `--json` carries it.
"""

import json

import pytest

from ocpkit.bench.hypersensitive import hypersensitive_ocp
from ocpkit.bench.reference import p3_guess, p3_ocp
from ocpkit.cli import main
from ocpkit.ocp import DirectCollocation, MultipleShooting
from ocpkit.ocp.solution.verdict import verdict


def test_the_euler_p3_plan_is_inaccurate():
    sol = p3_ocp().solve(MultipleShooting(N=50, integrator="euler"), guess=p3_guess())
    assert sol.success
    v = verdict(sol)
    assert not v.accurate and len(v.warnings) == 2
    # measured: 0.81 into the obstacle (squared distance, bound 9), 0.088 off the goal
    assert v.path_violation == pytest.approx(0.81, abs=0.02)
    assert v.path_relative == pytest.approx(v.path_violation / 10.0, rel=1e-6)
    assert v.final_error == pytest.approx(0.088, abs=0.005)
    assert "violates a path constraint by 0.8" in v.warnings[0]
    assert "misses the planned final state" in v.warnings[1]
    assert sol.stats.resim["max_path_violation"] == pytest.approx(v.path_violation)
    # Looser tolerances accept it: the checks are the tolerances, nothing else.
    assert verdict(sol, path_tol=0.1, final_tol=0.1).accurate


def test_a_refined_plan_without_path_constraints_is_accurate():
    sol = hypersensitive_ocp(10.0).solve(DirectCollocation(N=4), refine=1e-7)
    v = verdict(sol)
    assert v.accurate and v.warnings == () and v.path_violation is None
    assert v.final_error < 1e-5
    assert v.as_dict()["accurate"] is True
    assert v.summary().startswith("plan accurate by re-simulation (cvodes)")


def test_cli_prints_the_verdict_next_to_the_status(capsys):
    assert main(["solve", "quadrotor", "--integrator",
                 "euler"]) == 0  # the solver converged: exit code 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first == "quadrotor: converged (Solve_Succeeded); plan INACCURATE by re-simulation"
    assert "WARNING: the accurate re-simulation violates a path constraint by 0.8" in out
    assert main(["solve", "quadrotor", "--integrator", "euler", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["verdict"]["accurate"] is False
    assert data["verdict"]["path_violation"] == pytest.approx(0.81, abs=0.02)
    assert len(data["verdict"]["warnings"]) == 2
    assert main(["solve", "quadrotor", "--integrator", "euler", "--json", "--no-resim"]) == 0
    assert "verdict" not in json.loads(capsys.readouterr().out)
