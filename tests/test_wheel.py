"""A wheel built from this checkout installs into a fresh virtual environment, carries its
licence and type marker, and runs ``ocpkit demo`` away from the checkout (slow: it builds,
installs the dependencies from pip's cache and runs the four reference examples).
"""

import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_installs_in_a_fresh_venv_and_runs_the_demo(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(ROOT),
                    "-w", str(dist)], check=True, timeout=600)
    (wheel,) = dist.glob("ocpkit-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "ocpkit/py.typed" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert {f"ocpkit/_examples/{n}" for n in ("_common.py", "01_turtlebot_rollouts.py",
                                              "04_quadrotor_gain_scheduling.py")} <= set(names)

    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bin_dir = env_dir / "bin"
    subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "-q", str(wheel)],
                   check=True, timeout=900)
    work = tmp_path / "elsewhere"  # not the checkout: nothing can be found next to it
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "OCPKIT_OUT")}
    env["MPLBACKEND"] = "Agg"
    version = subprocess.run([str(bin_dir / "ocpkit"), "--version"], cwd=work, env=env,
                             capture_output=True, text=True, timeout=120)
    assert version.returncode == 0 and version.stdout.startswith("ocpkit 0.1.0 (casadi ")
    demo = subprocess.run([str(bin_dir / "ocpkit"), "demo"], cwd=work, env=env,
                          capture_output=True, text=True, timeout=900)
    assert demo.returncode == 0, demo.stderr[-3000:]
    site = subprocess.run([str(bin_dir / "python"), "-c", "import ocpkit; print(ocpkit.__file__)"],
                          cwd=work, env=env, capture_output=True, text=True, check=True).stdout
    assert str(env_dir) in site  # the installed copy ran, not the checkout
    for name in ("01_turtlebot_rollouts", "02_double_integrator_rollouts",
                 "03_unicycle_obstacle", "04_quadrotor_gain_scheduling"):
        assert len(list((work / "out" / name).glob("*.png"))) >= 1, name
        assert f"figures in out/{name}]" in demo.stdout
    # the P1 table's spec optimum and the P3 plan's final time, as the examples print them
    assert "14.652" in demo.stdout and "8.534" in demo.stdout
