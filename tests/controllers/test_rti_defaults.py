"""A real-time MPC is quiet and fast by default (issue 24): qrqp unless the options name a QP
solver, and no qpOASES licence banner from any MPC built on sqpmethod.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocpkit.controllers import MPC
from ocpkit.dynamics import DoubleIntegrator
from ocpkit.ocp import OCP, MultipleShooting


def _regulator() -> OCP:
    ocp = OCP(DoubleIntegrator(a_max=1.0), horizon=1.0)
    ocp.minimize(running=lambda x, u: (x["x"] - 1.0) ** 2 + 0.1 * (u["ax"] ** 2 + u["ay"] ** 2))
    return ocp


def _controls(mpc: MPC, steps: int = 8) -> np.ndarray:
    x = np.array([0.0, 0.0, 0.5, 0.0])
    return np.array([mpc(k * mpc.sampling_time, x) for k in range(steps)])


def test_real_time_uses_qrqp_unless_told_and_prints_nothing(capsys):
    default = MPC(_regulator(), MultipleShooting(N=10), solver="sqpmethod", real_time=True)
    assert default.nlp.options["qpsol"] == "qrqp"
    u_qrqp = _controls(default)
    told = MPC(_regulator(), MultipleShooting(N=10), solver="sqpmethod",
               solver_options={"qpsol": "qpoases"}, real_time=True)
    assert told.nlp.options["qpsol"] == "qpoases"
    u_qpoases = _controls(told)
    assert capsys.readouterr().out == ""  # no banner, no iteration table
    # The same QPs, solved by two active-set solvers: the same controls.
    np.testing.assert_allclose(u_qrqp, u_qpoases, atol=1e-8)
    assert not default.failures and not told.failures


def test_an_sqpmethod_mpc_with_qpoases_prints_no_banner(capsys):
    mpc = MPC(_regulator(), MultipleShooting(N=10), solver="sqpmethod")
    assert mpc.nlp.options["qpsol"] == "qpoases"
    u = _controls(mpc, steps=3)
    assert capsys.readouterr().out == ""
    assert np.all(np.isfinite(u)) and len(mpc.stats) == 3
    assert mpc.stats[-1].max_violation == pytest.approx(0.0, abs=1e-6)
