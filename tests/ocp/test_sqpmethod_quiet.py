"""sqpmethod prints nothing unless asked, and with qrqp repeats itself exactly."""

from __future__ import annotations

import numpy as np
import pytest

from ocpkit.ocp import MultipleShooting
from ocpkit.ocp.quiet import strip_banner

from .conftest import build_p1


def test_sqpmethod_build_and_solve_print_nothing(capfd):
    sol = build_p1(1.0).solve(MultipleShooting(N=5), solver="sqpmethod")
    assert sol.success
    out, err = capfd.readouterr()
    assert "qpOASES" not in out and out.strip() == ""


def test_output_the_user_asks_for_still_comes(capfd):
    build_p1(1.0).solve(MultipleShooting(N=5), solver="sqpmethod",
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
    tr = MultipleShooting(N=8)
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
