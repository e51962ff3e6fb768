"""The boundary-layer bench problem: its analytic optimum, and refinement reaching it."""

import argparse
import json

import numpy as np
import pytest

from ocpkit.bench import get_problem
from ocpkit.bench.cli import add_bench_arguments, run_bench
from ocpkit.bench.hypersensitive import hypersensitive_optimum
from ocpkit.ocp import DirectCollocation


@pytest.mark.parametrize("tf", [10.0, 50.0])
def test_optimum_formula_matches_the_analytic_trajectory(tf):
    # x*(t) = c1 e^{r t} + c2 e^{-r t}, u* = x*' + x*; J by a fine Simpson rule.
    r = np.sqrt(2.0)
    val = r * tf
    c1 = (1.5 * np.exp(-val) - 1) / (np.exp(-val) - np.exp(val))
    c2 = (1 - 1.5 * np.exp(val)) / (np.exp(-val) - np.exp(val))
    t = np.linspace(0.0, tf, 400_001)
    x = c1 * np.exp(r * t) + c2 * np.exp(-r * t)
    u = r * (c1 * np.exp(r * t) - c2 * np.exp(-r * t)) + x
    assert (x[0], x[-1]) == pytest.approx((1.5, 1.0), abs=1e-12)
    L = 0.5 * (x**2 + u**2)
    J = (t[1] - t[0]) / 3 * (L[0] + L[-1] + 4 * L[1:-1:2].sum() + 2 * L[2:-1:2].sum())
    assert hypersensitive_optimum(tf) == pytest.approx(J, rel=1e-8)
    # The stable form does not overflow where exp(r tf) would.
    assert np.isfinite(hypersensitive_optimum(1e4))
    assert hypersensitive_optimum(1e4) == pytest.approx(hypersensitive_optimum(1000.0), rel=1e-12)


def test_the_library_problem_needs_refinement_and_gets_its_optimum():
    problem = get_problem("hypersensitive")
    ref = problem.references[0].objective
    assert ref == pytest.approx(hypersensitive_optimum(1000.0), rel=1e-15)
    ocp = problem.build()
    uniform = ocp.solve(DirectCollocation(N=100, degree=3))
    assert uniform.success and abs(uniform.cost - ref) / ref > 1e-2  # the cruise eats the mesh
    refined = ocp.solve(DirectCollocation(N=10, degree=3), refine=1e-6)
    assert refined.success
    assert abs(refined.cost - ref) / ref <= 1e-6
    assert refined.N <= 200  # a uniform mesh needs about 3200 for 1e-6 (benchmarks/refinement.py)
    dt = np.diff(refined.t)
    assert dt.max() / dt.min() > 100  # small intervals in the layers, long ones in the cruise


def test_bench_refine_option_reports_the_final_N(tmp_path, capsys):
    parser = add_bench_arguments(argparse.ArgumentParser(prog="ocpkit bench"))
    args = parser.parse_args(["--problem", "hypersensitive", "block-move", "--method", "dc-radau3",
                              "--N", "10", "--refine", "1e-6", "--repeats", "1", "--json",
                              "--no-figures", "--jobs", "1", "--out", str(tmp_path)])
    assert run_bench(args) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["problem"]: r for r in out["records"]}
    hs, bm = rows["hypersensitive"], rows["block-move"]
    assert hs["success"] and hs["N"] == 10 and hs["final_N"] > 50 and hs["mesh_rounds"] > 2
    assert hs["objective_rel_error"] <= 1e-6
    assert bm["final_N"] == 10 and bm["mesh_rounds"] == 1  # exact on the first mesh
    assert "+refine=1e-06" in hs["method"]
    with pytest.raises(SystemExit):
        parser.parse_args(["--refine", "tight"])
    assert run_bench(parser.parse_args(["--refine", "-1", "--out", str(tmp_path)])) == 2
