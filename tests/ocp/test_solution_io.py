"""`Solution.save` / `Solution.load`: the suffix, clear errors for files it did not write,
and loaded solutions that re-simulate (built-in models) or say why not (a user's model).
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench.reference import p3_guess, p3_ocp
from ocpkit.dynamics import DoubleIntegrator, Model
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, Solution


@pytest.fixture(scope="module")
def p1_sol():
    from ocpkit.bench.reference import p1_guess, p1_ocp

    return p1_ocp(1.0).solve(MultipleShooting(N=30, integrator="euler"), guess=p1_guess("right"))


@pytest.mark.parametrize("name, written", [("p1", "p1.npz"), ("p1.npz", "p1.npz"),
                                           ("run.2", None)])
def test_save_keeps_npz_or_adds_it_to_a_bare_name(p1_sol, tmp_path, name, written):
    if written is None:  # "run.2" has suffix ".2": refused, not renamed
        with pytest.raises(ValueError, match=r"`path` must end in \.npz .* got .*run\.2"):
            p1_sol.save(tmp_path / name)
        assert list(tmp_path.iterdir()) == []
        return
    path = p1_sol.save(tmp_path / name)
    assert path == tmp_path / written and path.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == [written]


@pytest.mark.parametrize("suffix", [".json", ".npy", ".txt"])
def test_save_refuses_another_suffix(p1_sol, tmp_path, suffix):
    with pytest.raises(ValueError, match=rf"suffix '\{suffix}'"):
        p1_sol.save(tmp_path / f"sol{suffix}")
    assert list(tmp_path.iterdir()) == []  # nothing written under any name


def test_load_errors_name_the_argument(tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("tf = 14.65\n")
    with pytest.raises(ValueError, match=r"`path` .*notes\.npz.* is not a Solution archive"):
        Solution.load(text)
    other = tmp_path / "other.npz"
    np.savez(other, t=np.arange(3.0))
    with pytest.raises(ValueError,
                       match=r"without 'meta', 'x', 'u': not written by Solution\.save"):
        Solution.load(other)
    single = tmp_path / "one.npy"
    np.save(single, np.arange(3.0))
    with pytest.raises(ValueError, match=r"holds one array \(\.npy\)"):
        Solution.load(single)
    with pytest.raises(FileNotFoundError, match="`path` .*missing.npz"):
        Solution.load(tmp_path / "missing.npz")


def test_loaded_p1_resimulates_as_the_original(p1_sol, tmp_path):
    back = Solution.load(p1_sol.save(tmp_path / "p1"))
    assert type(back.model).__name__ == "Unicycle"
    a, b = p1_sol.resimulate("cvodes"), back.resimulate("cvodes")
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-9)
    assert b.node_error == pytest.approx(a.node_error, rel=1e-6)
    assert 1e-3 < b.node_error < 0.2  # Euler's plan against CVODES: a few centimetres


def test_load_solution_without_the_types_reads_them_from_the_class(p1_sol, tmp_path):
    """`load_solution(Solution, path)` (no types passed) reads the same as `Solution.load`."""
    import dataclasses

    from ocpkit.ocp.solution.io import load_solution
    from ocpkit.ocp.solution.solution import SolveStats, Violation

    named = [Violation("dynamics gap at node 3", 0.25), Violation("bound of v", 1e-3)]
    sol = dataclasses.replace(p1_sol, violations=named)
    path = sol.save(tmp_path / "p1")
    a, b = load_solution(Solution, path), Solution.load(path)
    assert type(a.stats) is SolveStats and a.stats == b.stats == p1_sol.stats
    assert [type(v) for v in a.violations] == [Violation, Violation]
    assert a.violations == b.violations == named
    np.testing.assert_array_equal(a.x, p1_sol.x)
    assert a.cost == p1_sol.cost


def test_loaded_collocation_plan_keeps_its_control_polynomials(tmp_path):
    from ocpkit.bench.reference import p1_guess, p1_ocp

    dc = p1_ocp(1.0).solve(DirectCollocation(N=20, degree=3), guess=p1_guess("right"))
    back = Solution.load(dc.save(tmp_path / "dc"))
    assert back.resimulate("cvodes").node_error == pytest.approx(
        dc.resimulate("cvodes").node_error, rel=1e-6)
    assert back.resimulate("cvodes").node_error < 1e-4


def test_loaded_quadrotor_keeps_its_parameters(tmp_path):
    ocp = p3_ocp()
    sol = ocp.solve(MultipleShooting(N=30, integrator="rk4"), guess=p3_guess())
    back = Solution.load(sol.save(tmp_path / "p3"))
    assert back.model.params == sol.model.params
    assert back.resimulate("rk4").final_error == pytest.approx(
        sol.resimulate("rk4").final_error, rel=1e-6, abs=1e-12)


def test_double_integrator_keeps_its_limit(tmp_path):
    ocp = OCP(DoubleIntegrator(a_max=2.0), horizon=2.0)
    ocp.initial_state([0.0, 0.0, 0.0, 0.0])
    ocp.final_state([1.0, 0.0, 0.0, 0.0])
    ocp.minimize(running=lambda x, u: u["ax"] ** 2 + u["ay"] ** 2)
    sol = ocp.solve(MultipleShooting(N=20, integrator="rk4"))
    back = Solution.load(sol.save(tmp_path / "di"))
    assert back.model.control_bounds["ax"] == (-2.0, 2.0)
    # RK4 is exact on a double integrator under piecewise-constant controls
    assert back.resimulate("cvodes").node_error < 1e-8


def test_loaded_user_model_says_to_set_it(tmp_path):
    cart = Model(states=["pos", "vel"], controls=["force"], params={"mass": 1.0},
                 ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"] / p["mass"]), name="cart")
    ocp = OCP(cart, horizon=1.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["force"] ** 2)
    sol = ocp.solve(MultipleShooting(N=10, integrator="rk4"))
    back = Solution.load(sol.save(tmp_path / "cart"))
    assert back.model is None
    with pytest.raises(OCPDefinitionError,
                       match=r"its model 'cart' is a user Model.*set `sol.model`"):
        back.resimulate()
    back.model = cart
    assert back.resimulate("cvodes").node_error < 1e-8  # RK4 on a linear ode, fine controls
    # saved again, a loaded user-model solution still says what its model was
    again = Solution.load(back.save(tmp_path / "cart2"))
    again.model = None
    with pytest.raises(OCPDefinitionError, match="'cart' is a user Model"):
        again.resimulate()
