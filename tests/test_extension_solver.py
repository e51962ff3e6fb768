"""A solver of one's own: a `Solver` object, used without registering it, through the public
API; and every registered solver's object complete and true to what its solver does.
"""

from __future__ import annotations

import pickle
from dataclasses import FrozenInstanceError, replace

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench.reference import p1_ocp
from ocpkit.controllers import MPC
from ocpkit.dynamics import DoubleIntegrator
from ocpkit.errors import OptionError
from ocpkit.ocp import (
    OCP,
    SOLVERS,
    DirectCollocation,
    MultipleShooting,
    Solver,
    Trajectory,
)
from ocpkit.ocp.solvers.option_names import NLPSOL_COMMON
from ocpkit.ocp.solvers.registry import budget_options, resolve_options, solver_preset

P1_TF = 14.6520  # README / homework: MultipleShooting(N=50, integrator="euler")

#: IPOPT under another name: the same plugin, its own defaults, nothing registered.
TOY = Solver(
    name="toy_ipopt",
    plugin="ipopt",
    description="IPOPT under another name (a test's own solver)",
    defaults={"print_time": False, "error_on_fail": False,
              "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-8}},
    iteration_option="ipopt.max_iter",
    success_statuses=frozenset({"Solve_Succeeded"}),
    limit_statuses=frozenset({"Maximum_Iterations_Exceeded"}),
)


def _p1_ms() -> MultipleShooting:
    return MultipleShooting(N=50, integrator="euler")


# -- the toy solver through the public API -------------------------------------------------
def test_a_toy_solver_solves_p1_to_the_reference_optimum_and_reports_its_name():
    sol = p1_ocp().solve(_p1_ms(), solver=TOY)
    assert sol.success, sol.message
    assert abs(sol.tf - P1_TF) < 1e-3
    assert sol.stats.solver == "toy_ipopt"
    assert sol.message.startswith("toy_ipopt converged (Solve_Succeeded)")
    assert sol.status in TOY.success_statuses
    ref = p1_ocp().solve(_p1_ms(), solver="ipopt")  # the same plugin: the same optimum
    assert abs(sol.tf - ref.tf) < 1e-6 and abs(sol.cost - ref.cost) < 1e-6 * abs(ref.cost)
    assert "toy_ipopt" not in SOLVERS  # used, never registered


def test_a_toy_solver_samples_like_the_registered_one():
    sol = p1_ocp().solve(_p1_ms(), solver=TOY)
    ref = p1_ocp().solve(_p1_ms(), solver="ipopt")
    np.testing.assert_allclose(sol.x_at(sol.t), sol.x, rtol=0, atol=1e-9)  # nodes as solved
    mid = 0.5 * (sol.t[:-1] + sol.t[1:])
    assert sol.x_at(mid).shape == (50, 3)
    np.testing.assert_allclose(sol.x_at(mid), ref.x_at(mid), rtol=0, atol=1e-5)
    np.testing.assert_allclose(sol.u_at(mid), ref.u_at(mid), rtol=0, atol=1e-5)


def test_a_toy_solver_refines_the_mesh_as_the_registered_one():
    tol = 1e-6
    sol = p1_ocp().solve(DirectCollocation(N=8), solver=TOY, refine=tol)
    ref = p1_ocp().solve(DirectCollocation(N=8), solver="ipopt", refine=tol)
    history = sol.stats.mesh_history
    assert sol.success and sol.stats.solver == "toy_ipopt"
    assert len(history) >= 2 and history[-1]["max_error"] <= tol < history[0]["max_error"]
    assert [h["N"] for h in history] == [h["N"] for h in ref.stats.mesh_history]
    assert abs(sol.tf - ref.tf) < 1e-5


def test_a_toy_solver_runs_a_trajectory_an_mpc_and_an_exported_plan():
    ocp = p1_ocp()
    single = ocp.solve(_p1_ms(), solver=TOY)
    tsol = Trajectory([p1_ocp()]).solve(_p1_ms(), solver=TOY)
    assert tsol.success and abs(tsol.cost - single.cost) <= 1e-8 * abs(single.cost)

    di = OCP(DoubleIntegrator(), horizon=2.0)
    di.minimize(running=lambda x, u: x["x"] ** 2 + x["y"] ** 2
                + 0.1 * u["ax"] ** 2 + 0.1 * u["ay"] ** 2)
    x0 = np.array([1.0, 0.0, 0.0, 0.0])
    u_toy = MPC(di, MultipleShooting(N=20, integrator="rk4"), solver=TOY)(0.0, x0)
    u_ref = MPC(di, MultipleShooting(N=20, integrator="rk4"), solver="ipopt")(0.0, x0)
    np.testing.assert_allclose(u_toy, u_ref, atol=1e-6)
    assert u_toy[0] == pytest.approx(-0.5, abs=1e-6)  # at the control bound
    with pytest.raises(OptionError, match=r"`max_time` needs solver='ipopt'.*toy_ipopt has no"):
        MPC(di, MultipleShooting(N=20, integrator="rk4"), solver=TOY, max_time=0.01)

    fn = ocp.to_function(_p1_ms(), solver=TOY)
    tf = float(fn(single.x[0], [1.0])[3])  # P1: x0 and alpha = 1
    assert abs(tf - single.tf) < 1e-6


def test_a_variant_of_a_registered_solver_is_one_replace():
    loose = replace(SOLVERS["ipopt"], name="ipopt_loose",
                    defaults={**SOLVERS["ipopt"].defaults, "ipopt": {
                        **SOLVERS["ipopt"].defaults["ipopt"], "tol": 1e-6}})
    sol = p1_ocp().solve(_p1_ms(), solver=loose)
    assert sol.success and sol.stats.solver == "ipopt_loose"
    assert abs(sol.tf - P1_TF) < 1e-3
    assert loose.plugin_options is SOLVERS["ipopt"].plugin_options  # the rest is IPOPT's
    assert SOLVERS["ipopt"].defaults["ipopt"]["tol"] == 1e-8  # the registered one unchanged


def test_the_registry_and_the_solvers_are_read_only():
    with pytest.raises(TypeError):
        SOLVERS["toy_ipopt"] = TOY  # type: ignore[index]
    with pytest.raises(FrozenInstanceError):
        TOY.name = "other"  # type: ignore[misc]
    with pytest.raises(TypeError):
        SOLVERS["ipopt"].defaults["print_time"] = True  # type: ignore[index]
    with pytest.raises(OptionError, match=r"unknown `solver` 'toy_ipopt'"):
        p1_ocp().solve(_p1_ms(), solver="toy_ipopt")  # a name is only the registry's
    again = pickle.loads(pickle.dumps(TOY))  # through plain values: a copy, not the same
    assert again is not TOY and again.defaults == TOY.defaults and again.name == TOY.name
    with pytest.raises(ValueError, match=r"`Solver.plugin`"):
        Solver(name="bad", plugin="")
    with pytest.raises(ValueError, match="both success and"):
        Solver(name="bad", plugin="ipopt", success_statuses=frozenset({"A"}),
               limit_statuses=frozenset({"A"}))


# -- every registered solver: a complete object, true to its solver -------------------------
@pytest.mark.parametrize("name", list(SOLVERS))
def test_every_registered_solver_object_is_complete(name):
    s = SOLVERS[name]
    assert isinstance(s, Solver) and s.name == name and solver_preset(name) is s
    assert s.available(), f"this CasADi has no {s.plugin} plugin"
    assert s.description
    # the option-name table is what this CasADi lists for the plugin
    assert s.top_options == NLPSOL_COMMON | frozenset(ca.nlpsol_options(s.plugin))
    assert set(s.defaults) - {s.plugin} <= s.top_options  # top-level defaults are options
    if s.plugin_options is not None and s.plugin in s.defaults:
        assert set(s.defaults[s.plugin]) <= s.plugin_options
    assert s.success_statuses and s.limit_statuses
    assert not s.success_statuses & s.limit_statuses
    assert s.iteration_option is not None  # every solver ocpkit ships bounds its iterations
    if s.stagewise:
        assert s.equality_flags  # a stage-wise layout comes with the equality flags
    # every option path the object names is one the solver accepts (checked as a user's)
    opts = resolve_options(s, None)
    user = {s.iteration_option: 7, **({s.time_option: 0.5} if s.time_option else {})}
    checked = resolve_options(s, user)  # dotted paths, as a user writes them
    assert s.option_value(checked, s.iteration_option) == 7
    if s.time_option:
        assert s.option_value(checked, s.time_option) == 0.5
    budget = budget_options(s, 7, 0.5 if s.time_option else None)
    assert all(s.option_value(budget, path) == v for path, v in user.items())
    for key, value in {**s.warm_options, **s.mpc_warm_options}.items():
        assert s.option_value(resolve_options(s, {f"{s.plugin}.{key}": value}),
                              f"{s.plugin}.{key}") == value
    if s.quasi_newton:
        resolve_options(s, dict(s.quasi_newton))
    if s.codegen_options is not None:
        resolve_options(s, dict(s.codegen_options))
    if s.mpc_mu_per_tol is not None:
        tol = s.option_value(opts, f"{s.plugin}.tol")
        assert s.replan_options(opts)["mu_init"] == pytest.approx(s.mpc_mu_per_tol * tol)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_every_registered_solver_reports_a_success_status_it_lists(name):
    s = SOLVERS[name]
    sol = p1_ocp().solve(MultipleShooting(N=10, integrator="euler"), solver=s)
    assert sol.success and sol.status in s.success_statuses


@pytest.mark.parametrize("name", [n for n in SOLVERS if n != "fatrop"])
def test_a_spent_iteration_budget_is_a_limit_status(name):
    # fatrop (CasADi 3.8's interface) reports a spent iteration budget as status 1,
    # SOLVER_RET_UNKNOWN: no status says it, so it is left out here.
    s = SOLVERS[name]
    ocp, tr = p1_ocp(), MultipleShooting(N=10, integrator="euler")
    flat = {s.iteration_option: 2}
    sol = ocp.solve(tr, solver=s, solver_options=flat)
    assert not sol.success and sol.status in s.limit_statuses
    assert s.is_limited({"return_status": sol.status})
    assert not s.is_limited({"return_status": next(iter(s.success_statuses))})


def test_a_plugin_missing_from_the_option_tables_gets_casadis_own_option_names():
    if not ca.has_nlpsol("blocksqp"):
        pytest.skip("this CasADi has no blocksqp plugin")
    other = Solver(name="toy_blocksqp", plugin="blocksqp")  # no entry in option_names.py
    assert {"print_time", "max_iter", "qpsol"} <= other.top_options
    assert resolve_options(other, {"max_iter": 5})["max_iter"] == 5
    with pytest.raises(OptionError, match=r"unknown toy_blocksqp option 'max_itr'.*'max_iter'"):
        resolve_options(other, {"max_itr": 5})
