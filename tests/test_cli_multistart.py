"""`ocpkit solve PROBLEM --starts K`: the distinct optima as a table and as JSON."""

import json

import pytest

from ocpkit.cli import main


def test_starts_json_lists_both_passages_of_p1(capsys):
    assert main(["solve", "unicycle", "--starts", "4", "--workers", "2", "--json",
                 "--integrator", "euler"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["starts"] == 4 and out["failures"] == []
    assert [round(o["tf"], 4) for o in out["optima"]] == [14.5959, 14.652]
    assert sum(o["count"] for o in out["optima"]) == 4
    assert out["best"]["cost"] == pytest.approx(18.967733, abs=1e-5)


def test_starts_table(capsys):
    assert main(["solve", "unicycle", "--starts", "3", "--workers", "1", "--integrator",
                 "euler"]) == 0
    captured = capsys.readouterr()
    assert "unicycle: multi-start: 3 starts, 2 distinct optima, 0 failed" in captured.out
    assert "18.967733" in captured.out and "3/3 starts done" in captured.err


@pytest.mark.parametrize("argv, message", [
    (["--starts", "0"], "`--starts` must be an integer >= 1"),
    (["--scheduler", "tcp://127.0.0.1:9"], "`--starts` must be an integer >= 1"),
    (["--starts", "2", "--scheduler", "tcp://127.0.0.1:9"],
     "`scheduler` 'tcp://127.0.0.1:9' is not reachable"),
    (["--starts", "2", "--workers", "0"], "`workers` must be >= 1"),
    (["--starts", "2", "--start-timeout", "-1"], "`start_timeout` must be finite and > 0"),
])
def test_bad_multistart_arguments(argv, message, capsys):
    assert main(["solve", "unicycle", *argv]) == 2
    assert message in capsys.readouterr().err
