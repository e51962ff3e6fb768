"""Plans exported as CasADi functions match `OCP.solve`; the generated C compiles and matches."""

import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Unicycle
from ocpkit.errors import OptionError
from ocpkit.ocp import OCP, MultipleShooting
from ocpkit.ocp.export import generate_c
from tests._small_problems import design_variable_ocp

X0 = [0.0, 0.0, 0.0]
X0_NEW, A_NEW = [0.1, -0.2, 0.3], 2.0
SOLVERS = [("sqpmethod", {"qpsol": "qrqp"}), ("ipopt", None), ("fatrop", None)]


def _ocp():
    ocp = OCP(Unicycle(), horizon=3.0)
    ocp.initial_state(X0)
    a = ocp.parameter("a", 1.0)
    ocp.minimize(running=lambda x, u: a * (u["v"] ** 2 + u["om"] ** 2) + (x["x"] - 2) ** 2
                 + (x["y"] - 1) ** 2 + 0.1 * x["th"] ** 2)
    ocp.bound_control("v", -1.0, 1.0)
    ocp.subject_to_path(lambda x, u: x["y"] <= 0.5)  # active: the optimum wants y -> 1
    return ocp


TR = MultipleShooting(N=10, integrator="rk4")


def _check(out, sol, tol):
    np.testing.assert_allclose(np.array(out["X"]).T, sol.x, atol=tol, rtol=0)
    np.testing.assert_allclose(np.array(out["U"]).T, sol.u, atol=tol, rtol=0)
    np.testing.assert_allclose(np.array(out["u0"]).ravel(), sol.u[0], atol=tol, rtol=0)
    assert float(out["tf"]) == pytest.approx(sol.tf, abs=tol)


@pytest.mark.parametrize("solver, options", SOLVERS)
def test_exported_function_matches_solve(solver, options):
    ocp = _ocp()
    f = ocp.to_function(TR, solver=solver, solver_options=options)
    assert isinstance(f, ca.Function)
    assert f.name_in() == ["x0", "p"] and f.name_out() == ["u0", "X", "U", "tf"]
    sol = ocp.solve(TR, solver=solver, solver_options=options)
    assert sol.success and sol.x[:, 1].max() == pytest.approx(0.5, abs=1e-6)
    _check(f(x0=X0, p=[1.0]), sol, 1e-8)
    # Another initial state and parameter: inputs of the function, no rebuild.
    builds = ocp.n_builds
    ocp.initial_state(X0_NEW)
    ocp.set_parameter("a", A_NEW)
    sol2 = ocp.solve(TR, solver=solver, solver_options=options)
    assert sol2.success and ocp.n_builds == builds
    g = ocp.to_function(TR, solver=solver, solver_options=options, with_guess=True)
    w0, _ = ocp._start(ocp.build(TR, solver, options), None)
    _check(g(x0=X0_NEW, p=[A_NEW], w0=w0), sol2, 1e-8)  # the same start: the same iterates
    _check(f(x0=X0_NEW, p=[A_NEW]), sol2, 1e-6)  # the export's own start, converged


def test_exported_function_runs_without_ocpkit(tmp_path):
    ocp = _ocp()
    f = ocp.to_function(TR, solver_options={"qpsol": "qrqp"})
    path = tmp_path / "plan.casadi"
    f.save(str(path))
    code = ("import sys, casadi; assert 'ocpkit' not in sys.modules; "
            f"f = casadi.Function.load({str(path)!r}); "
            f"print(float(f(x0={X0_NEW}, p=[{A_NEW}])['u0'][0]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    ocp.initial_state(X0_NEW)
    ocp.set_parameter("a", A_NEW)
    sol = ocp.solve(TR, solver="sqpmethod", solver_options={"qpsol": "qrqp"})
    assert float(out.stdout.strip().splitlines()[-1]) == pytest.approx(sol.u[0, 0], abs=1e-6)


def _compiler():
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


@pytest.mark.skipif(_compiler() is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_generated_c_compiles_and_matches(tmp_path):
    ocp = _ocp()
    source = generate_c(ocp, TR, tmp_path, name="unicycle_plan")
    assert source.exists() and (tmp_path / "unicycle_plan.h").exists()
    lib = tmp_path / "libunicycle_plan.so"
    subprocess.run([_compiler(), "-O1", "-shared", "-fPIC", str(source), "-o", str(lib), "-lm"],
                   check=True, capture_output=True)
    compiled = ca.external("unicycle_plan", str(lib))
    python = ocp.to_function(TR, solver_options={"qpsol": "qrqp"})
    for x0, a in ((X0, 1.0), (X0_NEW, A_NEW)):
        c_out, py_out = compiled(x0=x0, p=[a]), python(x0=x0, p=[a])
        for key in ("u0", "X", "U", "tf"):
            np.testing.assert_allclose(
                np.array(c_out[key]), np.array(py_out[key]), atol=1e-8, rtol=0)
    ocp.initial_state(X0_NEW)
    ocp.set_parameter("a", A_NEW)
    sol = ocp.solve(TR, solver="sqpmethod", solver_options={"qpsol": "qrqp"})
    _check(compiled(x0=X0_NEW, p=[A_NEW]), sol, 1e-6)


def test_generate_c_needs_qrqp(tmp_path):
    with pytest.raises(OptionError, match="qrqp"):
        generate_c(_ocp(), TR, tmp_path, solver_options={"qpsol": "qpoases"})


def test_measured_initial_export_skips_state_path_rows_at_node_zero():
    ocp = OCP(Unicycle(), horizon=3.0)  # no initial state: it is the function's input
    ocp.minimize(running=lambda x, u: u["v"] ** 2 + u["om"] ** 2 + (x["x"] - 2) ** 2)
    ocp.subject_to_path(lambda x, u: x["y"] <= 0.8)
    f = ocp.to_function(TR, solver="ipopt")
    out = f(x0=[0.0, 0.8 + 1e-4, 0.0], p=ca.DM(0, 1))  # starts just outside y <= 0.8
    X = np.array(out["X"])
    assert X[1, 0] == pytest.approx(0.8 + 1e-4) and X[1, 1:].max() <= 0.8 + 1e-7


def test_exported_function_of_an_ocp_with_a_design_variable_matches_solve():
    # min ∫u² + (x(1) - k)² + (k - 2)² with x' = u, x(0) = 0: x(1) = k/2 and k = 4/3 (cost 4/3)
    ocp = design_variable_ocp()
    tr = MultipleShooting(N=10, integrator="rk4")
    sol = ocp.solve(tr)
    assert sol.success and abs(sol.variables["k"][0] - 4.0 / 3.0) < 1e-6
    f = ocp.to_function(tr, "ipopt")
    X = np.asarray(f(np.array([0.0]), ocp.statement.parameter_values)[1])
    np.testing.assert_allclose(X.ravel(), sol.x[:, 0], atol=1e-7)
    assert abs(X.ravel()[-1] - 2.0 / 3.0) < 1e-6
