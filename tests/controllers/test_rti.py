"""RealTimeIteration: one SQP step as one function, against sqpmethod and a KKT solve."""

import shutil
import warnings

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers.rti import QP_FAILED, RTI_STATUS, RealTimeIteration
from ocpkit.errors import OptionError

QRQP = {"print_iter": False, "print_header": False, "print_info": False}


def _problem(curvature: float):
    """min (x0 - 1)^2 + (x1 - 2)^2 + curvature * x0 x1^2  s.t.  x0 + x1^2 - x2 = 0.5,
    x0 x2 >= 0.1 (inactive near the start), bounds on x1: a small nonlinear NLP.
    """
    w = ca.SX.sym("w", 3)
    p = ca.SX.sym("p", 1)
    f = (w[0] - 1) ** 2 + (w[1] - p[0]) ** 2 + curvature * w[0] * w[1] ** 2
    g = ca.vertcat(w[0] + w[1] ** 2 - w[2], w[0] * w[2])
    bounds = dict(lbx=[-5, -1.5, -5], ubx=[5, 1.5, 5], lbg=[0.5, 0.1], ubg=[0.5, np.inf])
    return w, p, f, g, bounds


def _inputs(bounds, x0=(0.4, 0.6, 0.3), lam_g=(0.0, 0.0)):
    return dict(x0=np.array(x0), p=np.array([2.0]), lam_x0=np.zeros(3),
                lam_g0=np.array(lam_g), **{k: np.array(v, float) for k, v in bounds.items()})


def test_a_step_is_sqpmethods_full_step_when_no_regularization_is_needed():
    w, p, f, g, bounds = _problem(0.0)  # convex cost, the Lagrangian's Hessian PD at lam = 0
    rti = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP)
    sqp = ca.nlpsol("s", "sqpmethod", {"x": w, "p": p, "f": f, "g": g}, {
        "qpsol": "qrqp", "qpsol_options": QRQP, "max_iter": 1, "max_iter_ls": 0,
        "convexify_strategy": "regularize", "print_header": False, "print_iteration": False,
        "print_status": False, "print_time": False, "error_on_fail": False})
    inputs = _inputs(bounds)
    res, stats = rti(inputs)
    ref = sqp(**inputs)
    assert stats == {"success": False, "return_status": RTI_STATUS, "iter_count": 1,
                     "unified_return_status": "SOLVER_RET_LIMITED"}
    np.testing.assert_allclose(res["x"], np.array(ref["x"]).ravel(), atol=1e-10, rtol=0)
    np.testing.assert_allclose(res["lam_g"], np.array(ref["lam_g"]).ravel(), atol=1e-9, rtol=0)
    assert np.abs(res["x"] - inputs["x0"]).max() > 0.1  # a real step
    # the cost and constraints reported are those at the new point
    F = ca.Function("F", [w, p], [f, g])
    fv, gv = F(res["x"], inputs["p"])
    assert res["f"][0] == pytest.approx(float(fv), abs=1e-12)
    np.testing.assert_allclose(res["g"], np.array(gv).ravel(), atol=1e-12)


def test_an_indefinite_hessian_is_lifted_to_the_gershgorin_margin():
    w, p, f, g, bounds = _problem(-3.0)  # the cost's Hessian is indefinite at the start
    margin = 1e-3
    rti = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP, margin=margin)
    inputs = _inputs(bounds)
    x0 = inputs["x0"]
    Hf = ca.Function("H", [w, p], [ca.hessian(f, w)[0]])
    H = np.array(Hf(x0, inputs["p"]))
    assert np.linalg.eigvalsh(H).min() < 0
    lower = min(H[i, i] - (np.abs(H[i]).sum() - abs(H[i, i])) for i in range(3))
    Hr = H + max(0.0, margin - lower) * np.eye(3)
    assert np.linalg.eigvalsh(Hr).min() >= margin - 1e-12
    # the QP with only the equality row active (x0 x2 >= 0.1 and the bounds inactive): a KKT
    # solve of the lifted Hessian
    J = np.array(ca.Function("J", [w], [ca.jacobian(g, w)])(x0))
    gr = np.array(ca.Function("gr", [w, p], [ca.gradient(f, w)])(x0, inputs["p"])).ravel()
    g0 = np.array(ca.Function("g", [w], [g])(x0)).ravel()
    K = np.block([[Hr, J[:1].T], [J[:1], np.zeros((1, 1))]])
    d = np.linalg.solve(K, np.concatenate([-gr, [0.5 - g0[0]]]))[:3]
    res, stats = rti(inputs)
    assert stats["return_status"] == RTI_STATUS
    x_new = x0 + d
    assert x_new[0] * x_new[2] > 0.1 and np.all(np.abs(x_new) < 1.5)  # indeed inactive
    np.testing.assert_allclose(res["x"], x_new, atol=1e-10, rtol=0)


def test_repeated_steps_converge_to_the_nlp_optimum():
    w, p, f, g, bounds = _problem(0.5)
    # The optimum: x1 at its bound 1.5, then min (x0 - 1)^2 + 0.5 * 2.25 x0 gives x0 = 0.4375,
    # and x2 = x0 + x1^2 - 0.5 = 2.1875 (x0 x2 = 0.957 >= 0.1 inactive).
    optimum = np.array([0.4375, 1.5, 2.1875])
    rti = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP, steps=10)
    res, stats = rti(_inputs(bounds))
    assert stats["iter_count"] == 10 and stats["return_status"] == RTI_STATUS
    np.testing.assert_allclose(res["x"], optimum, atol=1e-12, rtol=0)
    assert res["f"][0] == pytest.approx((0.4375 - 1) ** 2 + 0.25 + 0.5 * 0.4375 * 2.25, abs=1e-12)
    one, _ = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP)(_inputs(bounds))
    assert np.abs(one["x"] - optimum).max() > 1e-2  # one step is not there


def test_an_infeasible_qp_is_reported():
    w, p, f, g, bounds = _problem(0.0)
    bounds = {**bounds, "lbx": [-5, -0.1, -5], "ubx": [-4, 0.1, 5]}  # x0 + x1^2 - x2 = 0.5 ...
    bounds["lbg"], bounds["ubg"] = [0.5, 30.0], [0.5, np.inf]        # ... and x0 x2 >= 30
    rti = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res, stats = rti(_inputs(bounds, x0=(-4.5, 0.0, -5.0)))
    assert stats["return_status"] == QP_FAILED
    assert stats["unified_return_status"] != "SOLVER_RET_LIMITED"
    assert res["qp_violation"][0] > 1e-6


def test_bad_arguments_are_named():
    w, p, f, g, bounds = _problem(0.0)
    with pytest.raises(ValueError, match="`steps`"):
        RealTimeIteration(w, p, f, g, steps=0)
    with pytest.raises(OptionError, match="`convexify_strategy`"):
        RealTimeIteration(w, p, f, g, convexify="eigen-reflect")
    rti = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP)
    with pytest.raises(ValueError, match="unknown inputs.*'x_0'"):
        rti({"x_0": np.zeros(3)})


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                    reason="no C compiler on this machine")
def test_the_compiled_step_equals_the_interpreted_one(tmp_path, monkeypatch):
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(tmp_path / "jit"))
    w, p, f, g, bounds = _problem(-1.0)
    inputs = _inputs(bounds)
    plain, _ = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP)(inputs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # compiled, no fallback
        rti = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP, jit=True)
    assert rti.fn.class_name() == "External"
    compiled, _ = rti(inputs)
    for key in ("x", "lam_x", "lam_g", "f", "g"):
        np.testing.assert_allclose(compiled[key], plain[key], atol=1e-12, rtol=0)


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                    reason="no C compiler on this machine")
def test_with_a_qp_solver_without_c_code_the_derivatives_are_compiled(tmp_path, monkeypatch):
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(tmp_path / "jit"))
    w, p, f, g, bounds = _problem(-1.0)
    inputs = _inputs(bounds)
    opts = {"printLevel": "none"}
    plain, _ = RealTimeIteration(w, p, f, g, qpsol="qpoases", qpsol_options=opts)(inputs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rti = RealTimeIteration(w, p, f, g, qpsol="qpoases", qpsol_options=opts, jit=True)
    assert rti.fn.class_name() == "MXFunction"
    assert list(tmp_path.joinpath("jit").glob("rti_data_*.so"))
    compiled, _ = rti(inputs)
    np.testing.assert_allclose(compiled["x"], plain["x"], atol=1e-12, rtol=0)
    reference, _ = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=QRQP)(inputs)
    np.testing.assert_allclose(compiled["x"], reference["x"], atol=1e-9, rtol=0)  # same QP
