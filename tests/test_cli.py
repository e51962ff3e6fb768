"""The `ocpkit` command: solve (tables and JSON), demo, and argument errors."""

import json

import pytest

from ocpkit.cli import main

JSON_FIELDS = {"tf", "cost", "success", "status", "iterations", "solve_time", "build_time",
               "max_violation"}


@pytest.mark.parametrize(
    "argv, tf",
    [
        (["solve", "unicycle", "--alpha", "10", "--integrator", "euler", "--json"], 14.4681),
        (["solve", "unicycle", "--alpha", "1", "--side", "left", "--integrator", "euler",
          "--json"], 14.5959),
        (["solve", "unicycle", "--alpha", "0.1", "--integrator", "euler", "--json",
          "--no-resim"], 25.0455),
        (["solve", "unicycle", "--method", "dc", "--N", "30", "--json"], 14.61),
        (["solve", "unicycle", "--method", "ss", "--integrator", "euler", "--side", "left",
          "--json"], 14.5959),
        (["solve", "unicycle", "--solver", "fatrop", "--integrator", "euler", "--json"], 14.6520),
        (["solve", "quadrotor", "--integrator", "euler", "--json"], 8.534734),
    ],
)
def test_solve_json(argv, tf, capsys):
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert JSON_FIELDS <= set(out)
    assert out["success"] is True
    assert out["tf"] == pytest.approx(tf, rel=2e-3)
    if "--no-resim" not in argv:
        assert out["resim"]["method"] == "cvodes" and out["resim"]["node_error"] >= 0


def test_solve_table(capsys):
    assert main(["solve", "unicycle", "--integrator", "euler", "--no-resim"]) == 0
    out = capsys.readouterr().out
    assert "tf          14.65" in out and "iterations" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", "unicycle", "--N", "0"], "`N` must be >= 1"),
        (["solve", "unicycle", "--solver", "ipopd"], "did you mean 'ipopt'"),
        (["solve", "unicycle", "--method", "ss", "--solver", "fatrop"], "stage-wise"),
        (["solve", "unicycle", "--method", "dc", "--degree", "12"], "`degree` must be <= 9"),
    ],
)
def test_solve_bad_arguments(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_demo_runs_every_reference_example(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in ("01_turtlebot_rollouts", "02_double_integrator_rollouts",
                 "03_unicycle_obstacle", "04_quadrotor_gain_scheduling"):
        assert f"=== {name}.py" in out
        assert list((tmp_path / name).glob("*.png")), name
        assert f"figures in {tmp_path / name}]" in out
