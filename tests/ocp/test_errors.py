"""Bad input fails before any solver runs, naming the argument; solver failure is data."""

import numpy as np
import pytest

from ocpkit.dynamics import Unicycle
from ocpkit.errors import DimensionError, OCPDefinitionError, OptionError, SolveError
from ocpkit.ocp import OCP, FreeTime, MultipleShooting

from .conftest import build_p1


def _ocp():
    return OCP(Unicycle(), horizon=FreeTime(guess=20.0))


@pytest.mark.parametrize(
    "call, exception, match",
    [
        (lambda o: o.initial_state([0.0, 0.0]), DimensionError,
         r"`initial_state` must have shape \(3,\)"),
        (lambda o: o.final_state([0.0, 0.0, 0.0, 1.0]), DimensionError,
         r"`final_state` must have shape \(3,\)"),
        (lambda o: o.initial_state([0.0, np.nan, 0.0]), DimensionError, "must be finite"),
        (lambda o: o.final_state(z=1.0), OCPDefinitionError, "unknown state 'z'"),
        (lambda o: o.final_state(X=1.0), OCPDefinitionError, "did you mean 'x'"),
        (lambda o: o.bound_control("speed", 0, 1), OCPDefinitionError, "unknown control 'speed'"),
        (lambda o: o.bound_control("v", 1.0, 0.0), OCPDefinitionError,
         "lower bound 1.0 > upper bound 0.0"),
        (lambda o: o.bound_state("y", 2.0, -1.0), OCPDefinitionError,
         "lower bound 2.0 > upper bound -1.0"),
        (lambda o: o.set_parameter("beta", 1.0), OCPDefinitionError, "unknown parameter 'beta'"),
        (lambda o: o.minimize(running=lambda x, u: x["x"] + x.vector), OCPDefinitionError,
         "must return a scalar"),
        (lambda o: o.minimize(running=lambda x, u: "cost"), OCPDefinitionError,
         "scalar expression"),
        (lambda o: o.minimize(), OCPDefinitionError, "needs a `running` or a `terminal`"),
        (lambda o: o.minimize(running=lambda x, u: u["w"]), OCPDefinitionError,
         "unknown control 'w'"),
        (lambda o: o.subject_to_path(lambda x, u: x["x"] ** 2), OCPDefinitionError,
         "must return a relation"),
        (lambda o: o.subject_to_path(lambda x, u: True), OCPDefinitionError,
         "must return a relation"),
        (lambda o: o.subject_to_final(lambda xf, tf: xf["th"] + tf), OCPDefinitionError,
         "must return a relation"),
        (lambda o: o.parameter("alpha", [1.0, np.inf]), DimensionError, "must be finite"),
    ],
)
def test_bad_definitions(call, exception, match):
    with pytest.raises(exception, match=match):
        call(_ocp())


@pytest.mark.parametrize(
    "make, exception, match",
    [
        (lambda: FreeTime(guess=0.0), OCPDefinitionError, "`guess` must be finite and > 0"),
        (lambda: FreeTime(guess=-1.0), OCPDefinitionError, "`guess` must be finite and > 0"),
        (lambda: FreeTime(guess=5.0, lower=6.0, upper=10.0), OCPDefinitionError, "must lie in"),
        (lambda: FreeTime(guess=5.0, lower=3.0, upper=2.0), OCPDefinitionError,
         "`upper` must be > `lower`"),
        (lambda: OCP(Unicycle(), horizon=-2.0), OCPDefinitionError, "`tf` must be finite and > 0"),
        (lambda: OCP(Unicycle(), horizon="long"), OCPDefinitionError, "`horizon` must be a float"),
        (lambda: OCP("unicycle", horizon=1.0), TypeError, "`model` must be an ocpkit Model"),
        (lambda: MultipleShooting(N=0, integrator="euler"), ValueError, "`N` must be >= 1"),
        (lambda: MultipleShooting(N=2.5, integrator="euler"), TypeError, "`N` must be an integer"),
        (lambda: MultipleShooting(N=10, integrator="rk45"), OCPDefinitionError,
         "`integrator` must be one of"),
        (lambda: MultipleShooting(N=10, substeps=0, integrator="euler"), ValueError,
         "`substeps` must be >= 1"),
        (lambda: MultipleShooting(N=3, mesh=[0.5, 0.5], integrator="euler"), OCPDefinitionError,
         r"`mesh` must have shape \(3,\)"),
        (lambda: MultipleShooting(N=2, mesh=[0.5, 0.6], integrator="euler"), OCPDefinitionError,
         "must sum to 1"),
    ],
)
def test_bad_constructors(make, exception, match):
    with pytest.raises(exception, match=match):
        make()


@pytest.mark.parametrize(
    "kwargs, exception, match",
    [
        ({"solver": "ipopd"}, OptionError, "unknown `solver` 'ipopd'; did you mean 'ipopt'"),
        ({"solver_options": {"ipopt.max_iterations": 5}}, OptionError, "did you mean 'max_iter'"),
        ({"solver_options": {"mu_stratgy": "adaptive"}}, OptionError, "did you mean 'mu_strategy'"),
        ({"solver_options": {"print_tme": False}}, OptionError, "did you mean 'print_time'"),
        ({"solver": "ipopt", "solver_options": {"fatrop.tol": 1e-6}}, OptionError,
         "is for 'fatrop', but the solver is 'ipopt'"),
        ({"solver": "sqpmethod", "solver_options": {"qpsol": "gurobi"}}, OptionError,
         "`qpsol` must be one of"),
        ({"solver": "sqpmethod", "solver_options": {"qpsol_options": {"printlevel": "none"}}},
         OptionError, "printLevel"),
        ({"solver_options": [("tol", 1)]}, OptionError, "`solver_options` must be a dict"),
        ({"guess": {"x": np.zeros((7, 3))}}, DimensionError,
         r"`guess\['x'\]` must have shape \(11, 3\)"),
        ({"guess": {"u": [1.0, 2.0, 3.0]}}, DimensionError,
         r"`guess\['u'\]` must have shape \(2,\)"),
        ({"guess": {"tf": -3.0}}, ValueError, r"`guess\['tf'\]` must be > 0"),
        ({"guess": {"y": 1.0}}, OptionError, "unknown `guess` key"),
        ({"guess": [1, 2]}, TypeError, "`guess` must be a Solution or a dict"),
    ],
)
def test_bad_solve_arguments_fail_before_any_build(kwargs, exception, match):
    ocp = build_p1()
    with pytest.raises(exception, match=match):
        ocp.solve(MultipleShooting(N=10, integrator="euler"), **kwargs)
    if "guess" not in kwargs:
        assert ocp.n_builds == 0


def test_transcription_argument_is_checked():
    with pytest.raises(TypeError, match="`transcription` must be a Transcription"):
        build_p1().solve(50)


def test_undeclared_symbol_in_cost_is_rejected():
    import casadi as ca

    ocp = build_p1()
    beta = ca.SX.sym("beta")
    with pytest.raises(OCPDefinitionError, match="declare them with `ocp.parameter`"):
        ocp.minimize(running=lambda x, u: beta * u["v"] ** 2)  # rejected where it is given


def test_goal_inside_obstacle_is_infeasible_and_names_the_constraint():
    ocp = build_p1(goal=np.array([2.5, 2.6, np.pi / 2]))
    sol = ocp.solve(MultipleShooting(N=50, integrator="euler"))
    assert not sol.success
    assert sol.status == "Infeasible_Problem_Detected"
    names = [v.name for v in sol.violations]
    assert "path constraint 0 at node 50" in names
    assert sol.x.shape == (51, 3) and np.all(np.isfinite(sol.x))  # the last iterate
    assert sol.stats.max_violation > 0.1
    with pytest.raises(SolveError, match="path constraint 0 at node 50"):
        sol.raise_for_status()


def test_fixed_horizon_too_short_is_infeasible():
    # 5 s at v <= 0.5 covers at most 2.5 m; the goal is 7 m away.
    ocp = build_p1(horizon=5.0)
    sol = ocp.solve(MultipleShooting(N=50, integrator="euler"))
    assert not sol.success
    assert sol.status == "Infeasible_Problem_Detected"
    assert any(v.name.startswith("continuity of") for v in sol.violations)
    assert "did not converge" in sol.message and "violated:" in sol.message
    with pytest.raises(SolveError, match="Infeasible_Problem_Detected"):
        sol.raise_for_status()


def test_iteration_limit_is_a_failed_solution_with_bounds_named():
    ocp = build_p1()
    sol = ocp.solve(MultipleShooting(N=50, integrator="euler"), solver_options={"max_iter": 2})
    assert not sol.success
    assert sol.status == "Maximum_Iterations_Exceeded"
    assert sol.violations, "the iterate after 2 iterations violates something"


def test_violated_control_bound_is_named():
    from ocpkit.ocp.session.diagnostics import violations

    ocp = build_p1()
    tr = MultipleShooting(N=10, integrator="euler")
    sol = ocp.solve(tr)
    nlp = ocp.build(tr)
    w = sol._w.copy()
    w[nlp.maps.u_idx[3, 0]] = 0.9  # v above its bound 0.5 at node 3
    found, worst = violations(
        nlp, w, np.asarray(nlp.solver.get_function("nlp_g")(w, ocp._p_value())).ravel(),
                              ocp._numbers(nlp))
    assert "bound on control v at node 3" in [v.name for v in found]
    assert worst >= 0.4 - 1e-12
