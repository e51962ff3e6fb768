"""The P2 examples reproduce the spec's numbers through their `main()`."""

from pathlib import Path

import numpy as np
import pytest


def test_turtlebot_example(import_example, tmp_path, capsys):
    res = import_example("01_turtlebot_rollouts").main(["--out", str(tmp_path)])
    np.testing.assert_allclose(res["noise_free_final"], [0.98168, 0.15433, 0.0], atol=1e-5)
    np.testing.assert_allclose(res["final_mean"], [0.9774, 0.1166, -0.0043], atol=5e-5)
    np.testing.assert_allclose(res["final_std"], [0.080, 0.126, 0.010], atol=5e-4)
    assert len(res["figures"]) == 3 and all(Path(f).is_file() for f in res["figures"])
    assert "mean [ 0.97743" in capsys.readouterr().out


def test_double_integrator_example(import_example, tmp_path):
    res = import_example("02_double_integrator_rollouts").main(["--out", str(tmp_path)])
    np.testing.assert_allclose(res["unclipped"]["noise_free_final"],
                               [0.15594, 0.00495, 0.0, 0.0100], atol=1e-5)
    np.testing.assert_allclose(res["clipped"]["noise_free_final"],
                               [0.10252, 0.00241, 0.0, 0.00486], atol=1e-5)
    assert len(res["figures"]) == 6 and all(Path(f).is_file() for f in res["figures"])


def test_output_folder_defaults_and_env(import_example, monkeypatch, tmp_path):
    common = import_example("_common")
    monkeypatch.setenv("OCPKIT_OUT", str(tmp_path / "base"))
    assert common.output_dir("demo") == tmp_path / "base" / "demo"
    assert common.output_dir("demo", tmp_path / "x") == tmp_path / "x"
    monkeypatch.delenv("OCPKIT_OUT")
    monkeypatch.setattr(common, "REPO", tmp_path)
    assert common.output_dir("demo") == tmp_path / "out" / "demo"
    with pytest.raises(SystemExit):
        common.parse(common.parser("d"), ["--bogus"])
