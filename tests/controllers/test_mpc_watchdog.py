"""fatrop inside `MPC` runs under the watchdog where its NLP can meet a NaN or inf: a re-plan
that would spin forever ends as a named failed step, and a clear NLP's re-plans fork nothing.
"""

from __future__ import annotations

import os
import time

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers import MPC
from ocpkit.dynamics import Model
from ocpkit.errors import SolveError
from ocpkit.ocp import OCP, MultipleShooting
from ocpkit.ocp.nlp import built
from ocpkit.ocp.solvers import watchdog

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")


def _hanging_mpc(on_failure):
    # finite at the start; an RK4 stage lands on pos = 1.3: finite values, infinite Jacobian
    # (fatrop then spins forever; tests/ocp/test_nan_honesty.py has the OCP case)
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(
        x["vel"], u["force"] + 0.1 * (1.3 - x["pos"]) ** 0.5))
    o = OCP(m, 2.0)
    o.final_state([0.5, 0])
    o.minimize(running=lambda x, u: 0.01 * u["force"] ** 2 - 100 * x["pos"])
    return MPC(o, MultipleShooting(N=10, integrator="rk4"), solver="fatrop",
               sampling_time=0.2, on_failure=on_failure)


def _replan(on_failure):
    """Run in a forked child of the test (so that a hang cannot stall the suite)."""
    watchdog.WATCHDOG_SECONDS = 1.0  # the limit of a small NLP, shortened for the test
    mpc = _hanging_mpc(on_failure)
    t0 = time.perf_counter()
    try:
        u = mpc(0.0, [0.0, 0.0]).tolist()
    except SolveError as exc:
        return {"raised": str(exc), "seconds": time.perf_counter() - t0}
    f = mpc.failures[0]
    return {"seconds": time.perf_counter() - t0, "reason": mpc.nlp.watchdog_reason(), "u": u,
            "failures": len(mpc.failures), "status": f.status, "message": f.message,
            "applied": f.applied, "stats": len(mpc.stats)}


def test_a_replan_that_would_spin_forever_is_a_named_failed_step():
    out = watchdog.guarded_call(lambda: _replan("shift"), seconds=60)
    assert out["reason"] == "sqrt"  # x**0.5: an infinite derivative at 0
    assert out["failures"] == 1 and out["status"] == watchdog.WATCHDOG_STATUS
    assert out["applied"] == "initial guess" and np.all(np.isfinite(out["u"]))
    assert out["message"].startswith("fatrop did not return within 1.03 s"), out  # 33 vars
    assert out["stats"] == 1
    assert 1.0 < out["seconds"] < 10.0


def test_on_failure_raise_names_the_watchdog():
    out = watchdog.guarded_call(lambda: _replan("raise"), seconds=60)
    assert out["raised"].startswith("MPC re-plan at t = 0 failed: fatrop did not return "
                                    "within 1.03 s and was stopped (watchdog)"), out
    assert out["seconds"] < 10.0


def test_a_clear_nlp_replans_in_the_process(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("a clear NLP must not fork")

    monkeypatch.setattr(built, "guarded_call", forbidden)
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]),
              control_bounds={"force": (-1.0, 1.0)})
    o = OCP(m, 1.0)
    o.minimize(running=lambda x, u: x["pos"] ** 2 + x["vel"] ** 2 + 0.1 * u["force"] ** 2)
    mpc = MPC(o, MultipleShooting(N=10, integrator="rk4"), solver="fatrop",
              sampling_time=0.1)
    assert mpc.nlp.watchdog_reason() is None
    x = np.array([1.0, 0.0])
    for k in range(3):
        u = mpc(0.1 * k, x)
        x = x + 0.1 * np.array([x[1], u[0]])
    assert mpc.failures == [] and len(mpc.stats) == 3
    assert u[0] < 0  # it pushes the cart back towards 0
