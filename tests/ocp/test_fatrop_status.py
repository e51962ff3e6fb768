"""fatrop's catch-all SOLVER_RET_UNKNOWN is replaced by the reason its iterate shows."""

from __future__ import annotations

import casadi as ca
import pytest

from ocpkit.ocp import MultipleShooting
from ocpkit.ocp.solvers.status import named_status
from tests._small_problems import rest_to_rest

OPTS = {"fatrop": {"max_iter": 50}}


@pytest.mark.parametrize("status, iterations, violation, expected", [
    ("SOLVER_RET_UNKNOWN", 50, 0.0, "Maximum_Iterations_Exceeded"),
    ("SOLVER_RET_UNKNOWN", 51, 1.0, "Maximum_Iterations_Exceeded"),
    ("SOLVER_RET_UNKNOWN", 10, 0.3, "Infeasible_Point"),
    ("SOLVER_RET_UNKNOWN", 10, 1e-9, "Numerical_Difficulties"),
    ("Solve_Succeeded", 50, 1.0, "Solve_Succeeded"),  # a named status is kept
])
def test_the_reason_is_read_from_the_iterate(status, iterations, violation, expected):
    assert named_status(status, "fatrop", OPTS, iterations, violation) == expected


def test_max_iter_at_the_top_level_counts_too():
    assert named_status("unknown", "sqpmethod", {"max_iter": 5}, 5, 0.0) == (
        "Maximum_Iterations_Exceeded")


def test_an_infeasible_fatrop_solve_is_named_infeasible():
    o = rest_to_rest()
    o.bound_state("pos", upper=0.5)  # the final state pos = 1 cannot be reached
    sol = o.solve(MultipleShooting(N=20), solver="fatrop")
    assert not sol.success
    assert sol.status == "Infeasible_Point"
    assert "(fatrop: SOLVER_RET_UNKNOWN)" in sol.message
    assert sol.stats.max_violation > 0.1


def test_a_fatrop_solve_stopped_by_max_iter_is_named_a_limit():
    o = rest_to_rest(lambda x, u: u["force"] ** 2 + x["pos"] ** 4 + ca.sin(10 * x["vel"]))
    sol = o.solve(MultipleShooting(N=20), solver="fatrop", solver_options={"fatrop.max_iter": 3})
    assert not sol.success
    assert sol.status == "Maximum_Iterations_Exceeded"
    assert sol.stats.iterations >= 3
