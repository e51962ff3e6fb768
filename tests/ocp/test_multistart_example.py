"""Example 07: the distinct optima of P3's plan and P1's two passages, with figures."""

import pytest


def test_local_optima_example(import_example, tmp_path, capsys):
    res = import_example("07_local_optima").main(["--out", str(tmp_path), "--starts", "8"])
    p3 = res["p3"]
    # from no guess: at least as good as the spec's optimum (the homework's plan)
    assert res["p3_best"] <= 11.172333 + 1e-6
    assert p3.best.cost <= p3.solutions[0].cost == pytest.approx(11.264834, abs=1e-5)
    costs = [o.cost for o in p3.optima]
    assert costs == sorted(costs) and len(costs) >= 3 and sum(o.count for o in p3.optima) <= 8
    assert sorted(round(tf, 4) for tf in res["p1_tfs"]) == [14.5959, 14.652]
    assert (tmp_path / "p3_optima.png").is_file() and (tmp_path / "p1_optima.png").is_file()
    assert "distinct optima" in capsys.readouterr().out
