"""`ocpkit bench` through `add_bench_arguments` and `run_bench`."""

import argparse
import json

import pytest

from ocpkit.bench.cli import add_bench_arguments, run_bench


def _run(argv, capsys):
    parser = add_bench_arguments(argparse.ArgumentParser(prog="ocpkit bench"))
    code = run_bench(parser.parse_args(argv))
    return code, capsys.readouterr()


def test_list_names_every_problem_and_method(capsys):
    code, out = _run(["--list", "--json"], capsys)
    info = json.loads(out.out)
    assert code == 0
    assert {p["name"] for p in info["problems"]} >= {"p1-alpha1", "p3-plan", "brachistochrone"}
    assert set(info["methods"]) == {"ms", "ss", "dc"} and info["methods"]["ms"]["available"]
    assert info["solvers"]["ipopt"] is True
    code, out = _run(["--list"], capsys)
    assert "block-move" in out.out and "J*=12" in out.out


def test_small_run_prints_a_table_and_resumes(tmp_path, capsys):
    argv = ["--problem", "block-move", "--method", "ms-rk4", "--N", "10", "20", "--repeats", "1",
            "--out", str(tmp_path), "--no-figures"]
    code, out = _run(argv + ["--json"], capsys)
    result = json.loads(out.out)
    assert code == 0 and result["cases"] == 2 and result["solved"] == 2
    # RK4 is exact for the double integrator: J_N = 12 N^2 / (N^2 - 1) with piecewise-constant u
    assert [r["objective"] for r in result["records"]] == pytest.approx(
        [1200 / 99, 4800 / 399], rel=1e-8)
    assert (tmp_path / "results.md").exists() and (tmp_path / "results.jsonl").exists()
    code, out = _run(argv + ["--quiet"], capsys)
    assert code == 0 and "2/2 cases solved" in out.out and "| block-move | ms-rk4 | 10 |" in out.out
    assert len((tmp_path / "results.jsonl").read_text().splitlines()) == 2


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--problem", "nope"], "unknown problem 'nope'"),
        (["--method", "rk4"], "`method` 'rk4' is not a method label"),
        (["--N", "0"], "`N` must be >= 1"),
        (["--jobs", "0"], "`--jobs` must be >= 1"),
        (["--repeats", "0"], "`repeats` must be >= 1"),
    ],
)
def test_bad_arguments_exit_2_naming_the_argument(argv, match, capsys, tmp_path):
    code, out = _run(argv + ["--out", str(tmp_path)], capsys)
    assert code == 2
    assert match in out.err


def test_user_problem_by_module_path_runs_isolated(tmp_path, capsys):
    # _bench_helpers.CRASHING's model calls os._exit: the case is recorded, the study goes
    # on; every case (this one) failed, so the command exits 1
    code, out = _run(["--problem", "_bench_helpers:CRASHING", "--method", "ms-rk4", "--N", "4",
                      "--repeats", "1",
                      "--out", str(tmp_path), "--no-figures", "--json"], capsys)
    result = json.loads(out.out)
    assert code == 1 and result["cases"] == 1 and result["solved"] == 0
    record = result["records"][0]
    assert record["status"] == "crashed" and "exit code 13" in record["reason"]
    assert "crashed: worker process died" in (tmp_path / "results.md").read_text()
