"""An MPC stays consistent with its OCP: a change after it was made is refused, the sampling
time lies within the horizon, and its records keep a bounded window.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocpkit.controllers import MPC, simulate
from ocpkit.controllers.window import RecentList
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import MultipleShooting

from .test_mpc import H, N, _linear_mpc_ocp, _riccati_gain


def test_an_ocp_changed_after_the_mpc_was_made_is_refused():
    di, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N), solver="ipopt")
    u = mpc(0.0, [1.0, 0.0, 0.0, 0.0])
    assert np.isfinite(u).all()
    ocp.subject_to_path(lambda x, u: x["x"] <= 0.1)  # the MPC's NLP has no such row
    with pytest.raises(OCPDefinitionError, match=r"`ocp` changed after the MPC was made"):
        mpc(0.2, [1.0, 0.0, 0.0, 0.0])


def test_new_bounds_are_numbers_the_mpc_takes_without_a_rebuild():
    di, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N), solver="ipopt")
    free = mpc(0.0, [1.0, 0.0, 0.0, 0.0])
    ocp.bound_control("ax", -0.05, 0.05)  # bounds are inputs of the NLP: taken at once
    held = mpc(0.2, [1.0, 0.0, 0.0, 0.0])
    assert abs(free[0]) > 0.05 and abs(held[0]) == pytest.approx(0.05, abs=1e-7)


@pytest.mark.parametrize("sampling_time", [5.0, 1.0 + 1e-6])
def test_a_sampling_time_past_the_horizon_is_refused(sampling_time):
    _, ocp = _linear_mpc_ocp()  # horizon H * N = 1 s
    with pytest.raises(ValueError, match=r"`sampling_time` must be <= the horizon tf = 1 s"):
        MPC(ocp, MultipleShooting(N=N), sampling_time=sampling_time)


def test_a_sampling_time_of_the_whole_horizon_is_accepted():
    _, ocp = _linear_mpc_ocp()
    assert MPC(ocp, MultipleShooting(N=N), sampling_time=1.0).sampling_time == 1.0


def test_the_records_keep_the_latest_window_and_the_law_is_unchanged():
    di, ocp = _linear_mpc_ocp()
    mpc = MPC(ocp, MultipleShooting(N=N, integrator="euler"), solver="ipopt", stats_window=4)
    sim = simulate(di, mpc, [1.0, -0.5, 0.3, 0.8], dt=H, steps=15, method="euler", clip=False)
    np.testing.assert_allclose(sim.u, -sim.x[:-1] @ _riccati_gain().T, atol=1e-6)
    assert len(mpc.stats) == 4 and mpc.stats.dropped == 11
    assert mpc.step_times.shape == (4,)
    assert mpc.stats[0].build_time == 0.0  # the first, cold re-plan was dropped


@pytest.mark.parametrize("window, error", [(0, ValueError), (2.5, TypeError), ("10", TypeError)])
def test_a_bad_stats_window_is_refused(window, error):
    _, ocp = _linear_mpc_ocp()
    with pytest.raises(error, match=r"`stats_window`"):
        MPC(ocp, MultipleShooting(N=N), stats_window=window)


def test_recent_list_keeps_the_newest_entries_in_order():
    r = RecentList(3)
    for i in range(10):
        r.append(i)
    assert r == [7, 8, 9] and r[0] == 7 and r[-1] == 9 and r[1:] == [8, 9]
    assert r.dropped == 7
    unbounded = RecentList(None)
    for i in range(5):
        unbounded.append(i)
    assert unbounded == [0, 1, 2, 3, 4] and unbounded.dropped == 0
    big = RecentList(32)  # dropped in batches of 32 // 16 = 2: 32 to 34 kept, newest last
    for i in range(100):
        big.append(i)
        assert 32 <= len(big) <= 34 or i < 32
        assert big[-1] == i and big == list(range(i + 1 - len(big), i + 1))
