"""`ocpkit` argument checks: --version, options that do not apply, ranges, bench arguments
checked before the study, and the exit status of a study in which every case failed.
"""

import json

import casadi as ca
import pytest

import ocpkit
from ocpkit.cli import build_parser, main


def test_version_names_ocpkit_casadi_and_python(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"ocpkit {ocpkit.__version__} (casadi {ca.__version__}, Python 3.")


def test_version_agrees_with_the_installed_metadata():
    from importlib.metadata import version

    assert version("ocpkit") == ocpkit.__version__


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", "quadrotor", "--alpha", "5"],
         "`--alpha` (P1's weight on time) applies to problem unicycle only, "
         "got problem 'quadrotor'"),
        (["solve", "quadrotor", "--side", "left"],
         "`--side` (P1's initial guess) applies to problem"),
        (["solve", "unicycle", "--method", "dc", "--integrator", "rk4"],
         "`--integrator` (the shooting integrator) applies to method ms or ss only, "
         "got method 'dc'"),
        (["solve", "unicycle", "--degree", "4"], "`--degree` (the collocation degree) applies to "
                                                 "method dc only, got method 'ms'"),
        (["solve", "unicycle", "--method", "ss", "--scheme", "legendre"], "`--scheme`"),
        (["solve", "unicycle", "--alpha", "-1"], "`--alpha` must be a finite number > 0"),
        (["solve", "unicycle", "--alpha", "0"], "got 0.0"),
        (["solve", "unicycle", "--alpha", "nan"], "got nan"),
    ],
)
def test_solve_refuses_options_that_do_not_apply(argv, message, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert message in captured.err
    assert captured.out == ""  # nothing was solved


def test_solve_defaults_still_apply(capsys):
    assert main(["solve", "unicycle", "--method", "dc", "--N", "20", "--no-resim", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["alpha"] == 1.0 and out["side"] == "right"
    text = out["transcription"]
    assert text.startswith("DirectCollocation") or "radau" in text.lower()


def test_solve_help_shows_every_default():
    solve = build_parser()._subparsers._group_actions[0].choices["solve"]
    for action in solve._actions:
        if action.dest in ("help", "no_resim", "json"):
            continue
        assert action.help, action.dest
        if action.dest != "problem":
            assert "default" in action.help, action.dest


@pytest.mark.parametrize(
    "argv, message",
    [
        (["bench", "--method", "ms-foo"],
         "`--method ms-foo`: `integrator` must be one of 'euler', 'rk4', 'cvodes', got 'foo'"),
        (["bench", "--method", "dc-radau12"], "`--method dc-radau12`: `degree` must be <= 9"),
        (["bench", "--solver", "ipoptt"], "unknown `solver` 'ipoptt'; did you mean 'ipopt'?"),
    ],
)
def test_bench_checks_arguments_before_the_study(argv, message, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "results.jsonl").exists()  # no case ran, nothing was recorded


def test_bench_exits_1_when_every_case_failed(tmp_path, capsys):
    argv = ["bench", "--problem", "p1-alpha1", "--method", "ms-euler", "--N", "20",
            "--timeout", "0.01", "--out", str(tmp_path), "--quiet", "--no-figures"]
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert "every case failed (1 of 1)" in captured.err
    assert "1 x time limit of 0.01 s exceeded" in captured.out  # the reason is printed
