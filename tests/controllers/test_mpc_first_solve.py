"""`MPC(..., first_solve="multistart")`: the first plan is the best of a multi-start search."""

import numpy as np
import pytest

from ocpkit.bench.reference import P3_START, p3_ocp
from ocpkit.controllers import MPC
from ocpkit.ocp import MultipleShooting

TR = MultipleShooting(N=50, integrator="euler")


def test_first_plan_is_the_best_of_the_search_and_beats_the_straight_line():
    x0 = np.array(P3_START)
    plain = MPC(p3_ocp(), TR, sampling_time=0.2)
    plain(0.0, x0)
    searched = MPC(p3_ocp(), TR, sampling_time=0.2, first_solve="multistart", starts=8)
    ms = searched.first_search
    assert ms.n == 8 and ms.best is not None
    searched(0.0, x0)
    # the measured state is the OCP's own initial state: the first plan is the search's best
    assert searched.plan.success and searched.plan.cost == pytest.approx(ms.best.cost, abs=1e-6)
    assert searched.plan.cost < plain.plan.cost - 1e-3
    assert ms.best.cost <= ms.solutions[0].cost
    searched.reset()  # a new run starts from the same best plan
    searched(0.0, x0)
    assert searched.plan.cost == pytest.approx(ms.best.cost, abs=1e-6)


@pytest.mark.parametrize("kwargs, match", [
    ({"first_solve": "many"}, "`first_solve` must be one of"),
    ({"first_solve": "multistart", "starts": 0}, "`starts` must be >= 1"),
])
def test_bad_first_solve(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MPC(p3_ocp(), TR, sampling_time=0.2, **kwargs)
