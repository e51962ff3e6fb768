"""sqpmethod prints nothing unless asked, and with qrqp repeats itself exactly."""

from __future__ import annotations

import numpy as np
import pytest

from ocpkit.ocp import MultipleShooting
from ocpkit.ocp.solvers.quiet import strip_banner

from .conftest import build_p1


def test_sqpmethod_build_and_solve_print_nothing(capfd):
    sol = build_p1(1.0).solve(MultipleShooting(N=5, integrator="euler"), solver="sqpmethod")
    assert sol.success
    out, err = capfd.readouterr()
    assert "qpOASES" not in out and out.strip() == ""


def test_output_the_user_asks_for_still_comes(capfd):
    build_p1(1.0).solve(MultipleShooting(N=5, integrator="euler"), solver="sqpmethod",
                        solver_options={"print_status": True})
    out, _ = capfd.readouterr()
    assert "Convergence achieved" in out and "qpOASES" not in out


def test_strip_banner_keeps_the_rest():
    banner = ("\nqpOASES -- An Implementation of the Online Active Set Strategy.\n"
              "Copyright (C) 2007-2015 by Hans Joachim Ferreau, Andreas Potschka,\n"
              "See the GNU Lesser General Public License for more details.\n\n")
    assert strip_banner("before" + banner + banner + "after\n") == "beforeafter\n"


def test_qrqp_is_accepted_and_repeats_itself_exactly():
    ocp = build_p1(1.0)
    tr = MultipleShooting(N=8, integrator="euler")
    sols = [ocp.solve(tr, solver="sqpmethod", solver_options={"qpsol": "qrqp"})
            for _ in range(3)]
    assert all(s.success for s in sols)
    assert len({s.stats.iterations for s in sols}) == 1
    for s in sols[1:]:
        np.testing.assert_array_equal(s.x, sols[0].x)
    assert sols[0].stats.max_violation < 1e-6
    # the same local optimum when IPOPT starts from it (P1 is not convex: not from anywhere)
    ipopt = ocp.solve(tr, guess={"x": sols[0].x, "u": sols[0].u, "tf": sols[0].tf})
    assert ipopt.cost == pytest.approx(sols[0].cost, rel=1e-6)


def test_sqpmethod_with_its_default_qpoases_repeats_itself_exactly():
    # qpOASES hot-starts each QP from the last one, across solves too: with one instance,
    # three identical solves took 100, 101 and 101 iterations here (see repeatable.py).
    ocp = build_p1(1.0)
    tr = MultipleShooting(N=8, integrator="euler")
    sols = [ocp.solve(tr, solver="sqpmethod") for _ in range(3)]
    assert all(s.success for s in sols)
    assert ocp.build(tr, solver="sqpmethod").options["qpsol"] == "qpoases"
    assert len({s.stats.iterations for s in sols}) == 1
    for s in sols[1:]:
        np.testing.assert_array_equal(s.x, sols[0].x)
        np.testing.assert_array_equal(s.u, sols[0].u)
        assert s.tf == sols[0].tf and s.cost == sols[0].cost
    assert sols[0].stats.max_violation < 1e-6
    # from a guess (the solver's warm path): the same, call after call
    guess = {"x": sols[0].x * 1.01, "u": sols[0].u, "tf": sols[0].tf}
    again = [ocp.solve(tr, solver="sqpmethod", guess=guess) for _ in range(2)]
    assert again[0].success and again[0].stats.iterations == again[1].stats.iterations
    np.testing.assert_array_equal(again[0].x, again[1].x)
    # the same local optimum as the cold solves
    assert again[0].cost == pytest.approx(sols[0].cost, rel=1e-8)


def test_a_fresh_sqpmethod_instance_reuses_the_derivatives():
    from ocpkit.ocp.solvers.repeatable import fresh_instance, needs_fresh_instance

    nlp = build_p1(1.0).build(MultipleShooting(N=5, integrator="euler"), solver="sqpmethod")
    assert needs_fresh_instance("sqpmethod", nlp.options)
    assert needs_fresh_instance("sqpmethod", {**nlp.options, "qpsol": "osqp"})
    assert not needs_fresh_instance("sqpmethod", {**nlp.options, "qpsol": "qrqp"})
    assert not needs_fresh_instance("ipopt", {})
    fresh = fresh_instance(nlp.solver, nlp.source, nlp.options)
    assert fresh is not nlp.solver and fresh.name() == nlp.solver.name()
    for name in ("nlp_hess_l", "nlp_jac_fg"):  # the same functions, not differentiated again
        assert fresh.get_function(name).__hash__() == nlp.solver.get_function(name).__hash__()


def test_sqpmethod_with_osqp_repeats_itself_exactly():
    # OSQP keeps its workspace between calls too (100, 101, 101 iterations with one instance)
    ocp = build_p1(1.0)
    tr = MultipleShooting(N=8, integrator="euler")
    sols = [ocp.solve(tr, solver="sqpmethod", solver_options={"qpsol": "osqp"})
            for _ in range(3)]
    assert all(s.success for s in sols)
    assert len({s.stats.iterations for s in sols}) == 1
    for s in sols[1:]:
        np.testing.assert_array_equal(s.x, sols[0].x)
    assert sols[0].stats.max_violation < 1e-6
