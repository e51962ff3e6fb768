"""Every example runs headless and prints / returns its key numbers.

P2's examples are checked number by number in tests/dynamics/test_rollout_examples.py and
P3's in tests/controllers/test_p3.py; this file checks P1's, and that no example is left
without a test.
"""

from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TESTED_ELSEWHERE = {
    "01_turtlebot_rollouts": "tests/dynamics/test_rollout_examples.py",
    "02_double_integrator_rollouts": "tests/dynamics/test_rollout_examples.py",
    "04_quadrotor_gain_scheduling": "tests/controllers/test_p3.py",
    "06_quadrotor_mpc": "tests/controllers/test_mpc_example.py",
    "07_local_optima": "tests/ocp/test_multistart_example.py",
}


def test_every_example_has_a_test():
    names = {p.stem for p in EXAMPLES.glob("[0-9][0-9]_*.py")}
    untested = names - set(TESTED_ELSEWHERE) - {"03_unicycle_obstacle", "05_multiphase_rocket"}
    assert not untested, f"examples without a test: {sorted(untested)}"
    root = Path(__file__).resolve().parents[1]
    for name, where in TESTED_ELSEWHERE.items():
        assert name in (root / where).read_text()


def test_p1_example_reproduces_the_spec(import_example, tmp_path, capsys):
    res = import_example("03_unicycle_obstacle").main(["--out", str(tmp_path)])
    rows = {(r["alpha"], r["side"]): r for r in res["rows"]}
    spec = {(0.1, "right"): 25.0455, (1.0, "right"): 14.6520, (10.0, "right"): 14.4681,
            (0.1, "left"): 24.9656, (1.0, "left"): 14.5959, (10.0, "left"): 14.4128}
    for key, tf in spec.items():
        assert rows[key]["tf"] == pytest.approx(tf, rel=1e-3)
        assert rows[key]["clearance"] >= -1e-6
    # Published qualitative result: large alpha saturates v and turns harder.
    assert rows[(10.0, "right")]["v_max"] == pytest.approx(0.5, abs=1e-6)
    assert rows[(0.1, "right")]["v_max"] < 0.45
    assert rows[(10.0, "right")]["max_abs_om"] == pytest.approx(1.0, abs=1e-3)
    assert rows[(1.0, "right")]["max_abs_om"] == pytest.approx(0.78, abs=0.01)
    assert len(list(tmp_path.glob("*.png"))) == 6
    assert "right (south-east)" in capsys.readouterr().out


def test_multiphase_rocket_example(import_example, tmp_path, capsys):
    ex = import_example("05_multiphase_rocket")
    res = ex.main(["--out", str(tmp_path)])
    assert res["apex"] == pytest.approx(1000.0, abs=1e-6)
    assert res["apex_resimulated"] == pytest.approx(1000.0, abs=0.05)  # the coast's RK4 holds
    # m' = -F / ve with F constant on each interval: propellant = mean(F) t_cut / ve
    assert res["propellant"] == pytest.approx(res["mean_thrust"] * res["cutoff_time"] / ex.VE,
                                              rel=1e-8)
    assert res["propellant"] == pytest.approx(9.28, abs=0.02)
    assert 9.2 < res["cutoff_time"] < 9.6 and res["mean_thrust"] > 1950.0
    assert res["max_brake"] < 0.01  # braking only wastes propellant
    assert (tmp_path / "rocket_burn_coast.png").is_file()
    assert "engine cut-off at t = " in capsys.readouterr().out
