"""examples/06_quadrotor_mpc.py: MPC in the homework's wind beats GS-LQR and keeps the margin."""

import pytest


def test_mpc_example(import_example, tmp_path):
    res = import_example("06_quadrotor_mpc").main(["--out", str(tmp_path)])
    rows = {r["controller"]: r for r in res["rows"]}
    mpc = rows["MPC (ipopt)"]
    assert res["mpc"]["failures"] == 0 and res["mpc"]["replans"] == 100
    assert mpc["final_error"] < 0.875  # the homework's GS-LQR
    assert mpc["closest_approach"] >= 3.0  # the plan's margin, on the fine simulation
    assert mpc["final_error"] < rows["GS-LQR (time)"]["final_error"]
    # The homework's nearest-node rule locks onto the start when simulated finer than the plan.
    assert rows["GS-LQR (nearest)"]["final_error"] > 10.0
    assert rows["GS-LQR (time)"]["final_error"] == pytest.approx(0.636, abs=0.01)
    assert rows["TVLQR"]["final_error"] < 1.0 and rows["dLQR (time)"]["final_error"] < 1.0
    assert rows["open loop"]["final_error"] > 8.0 and rows["open loop"]["closest_approach"] < 2.0
    assert res["mpc"]["median_iterations"] <= 5
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["mpc_step_times.png", "paths.png"]
