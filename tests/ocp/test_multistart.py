"""Multi-start search: the distinct optima of a double well, reproducibility, failures as
data, bad input, P1's two passages and the same optima on Dask.
"""

import os
import time

import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.errors import DimensionError, OptionError
from ocpkit.ocp import OCP, FreeTime, MultipleShooting, multistart
from ocpkit.ocp.multistart import make_starts

TILT = 0.2
TR = MultipleShooting(N=10, integrator="euler")


def double_well() -> OCP:
    """x' = u, x(0) = 0, T = 1, J = int u^2 + (x(1)^2 - 1)^2 + TILT x(1).

    The optimum for a final value c is the line x = c t (u = c), so J(c) = c^2 + (c^2 - 1)^2
    + TILT c, exactly, also after Euler: two minima, at the roots of 4 c^3 - 2 c + TILT = 0
    left and right of the local maximum.
    """
    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: u["u"])
    ocp = OCP(model, horizon=1.0)
    ocp.initial_state([0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2,
                 terminal=lambda xf, tf: (xf["x"] ** 2 - 1) ** 2 + TILT * xf["x"])
    return ocp


def _wells() -> list[tuple[float, float]]:
    roots = np.sort(np.roots([4.0, 0.0, -2.0, TILT]).real)
    return [(c, c**2 + (c**2 - 1) ** 2 + TILT * c) for c in roots[[0, 2]]]


def test_double_well_both_optima_with_their_counts():
    ms = multistart(double_well(), TR, 12, seed=3, workers=2, progress=False)
    assert not ms.failures and len(ms.solutions) == 12
    (c_left, j_left), (c_right, j_right) = _wells()
    assert [o.cost for o in ms.optima] == pytest.approx([j_left, j_right], abs=1e-7)
    assert [o.solution.x[-1, 0] for o in ms.optima] == pytest.approx([c_left, c_right], abs=1e-5)
    # each start counted once, in the well its solution ended in
    left = [i for i, s in enumerate(ms.solutions) if s.x[-1, 0] < 0]
    right = [i for i, s in enumerate(ms.solutions) if s.x[-1, 0] > 0]
    assert ms.optima[0].starts == tuple(left) and ms.optima[1].starts == tuple(right)
    assert ms.optima[0].count == len(left) > 0 and ms.optima[1].count == len(right) > 0
    assert ms.best is ms.optima[0].solution and ms.best.cost == min(s.cost for s in ms.solutions)
    # start 0 is the plain solve, and behaves as one (its model and problem came back)
    plain = double_well().solve(TR)
    assert ms.solutions[0].cost == pytest.approx(plain.cost, abs=1e-12)
    t = np.linspace(0.0, 1.0, 7)
    np.testing.assert_allclose(ms.solutions[0].x_at(t), plain.x_at(t), atol=1e-9)
    mine, theirs = ms.solutions[0].check(), plain.check()  # re-simulates with the model
    assert mine.node_error == pytest.approx(theirs.node_error, rel=1e-6, abs=1e-12)
    assert mine.accurate == theirs.accurate
    # each worker builds its NLP before it claims a start: no start (re)builds one
    assert all(s.stats.build_time == 0 for s in ms.solutions)
    assert len(ms.busy) == 2 and all(0 <= f <= 1 for f in ms.busy_fraction)
    assert sum(ms.busy) >= sum(s.stats.solve_time for s in ms.solutions) > 0
    table = ms.table()
    assert "2 distinct optima" in table and f"{j_left:.6f}" in table


def test_same_seed_same_starts_and_results_on_any_number_of_workers():
    ocp = double_well()
    nlp = ocp.build(TR)
    a, b, c = (make_starts(ocp, nlp, 6, s, 0.25) for s in (7, 7, 8))
    for sa, sb in zip(a[1:], b[1:]):
        np.testing.assert_array_equal(sa.guess["x"], sb.guess["x"])
        np.testing.assert_array_equal(sa.guess["u"], sb.guess["u"])
    assert not np.allclose(a[1].guess["x"], c[1].guess["x"])
    # start 0 is slow in a worker: on 2 workers it finishes last, on 1 first
    kw = {"seed": 7, "guess": {"x": SlowInWorker(0.5)}, "progress": False}
    one = multistart(ocp, TR, 6, workers=1, **kw)
    two = multistart(ocp, TR, 6, workers=2, **kw)
    assert one.where == "1 local worker" and two.where == "2 local workers"
    assert not one.failures and not two.failures
    assert [s.cost for s in one.solutions] == [s.cost for s in two.solutions]
    for a, b in zip(one.solutions, two.solutions):
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.u, b.u)
    assert [(o.cost, o.count, o.starts) for o in one.optima] == [(o.cost, o.count, o.starts)
                                                                 for o in two.optima]
    assert len(two.busy) == 2 and sum(two.busy) >= 0.5  # the slow start's half second counts


def test_free_horizon_starts_spread_over_the_bounds_and_more_starts_extend_fewer():
    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: u["u"])
    ocp = OCP(model, horizon=FreeTime(guess=2.0, lower=1.0, upper=4.0))
    ocp.initial_state([0.0])
    ocp.final_state([1.0])
    ocp.minimize(running=lambda x, u: 1 + u["u"] ** 2)
    nlp = ocp.build(TR)
    starts = make_starts(ocp, nlp, 41, 0, 0.25)
    tfs = np.array([s.guess["tf"] for s in starts[1:]])
    # a golden-ratio sequence in log scale: every fifth of [log 1, log 4] gets 8 +- 1 of 40
    assert tfs.min() >= 1.0 and tfs.max() <= 4.0
    counts = np.bincount(np.floor(np.log(tfs) / np.log(4.0) * 5).astype(int), minlength=5)
    assert counts.min() >= 7 and counts.max() <= 9
    for small, large in zip(make_starts(ocp, nlp, 6, 0, 0.25)[1:], starts[1:6]):
        assert small.label == large.label and small.guess["tf"] == large.guess["tf"]
        np.testing.assert_array_equal(small.guess["x"], large.guess["x"])


class SlowInWorker:
    """A guess x(t) that takes `delay` seconds in a worker (at once in the test's process)."""

    def __init__(self, delay: float) -> None:
        self.parent, self.delay, self.slept = os.getpid(), delay, False

    def __call__(self, t):
        if os.getpid() != self.parent and not self.slept:
            self.slept = True  # once in each worker that unpickled it
            time.sleep(self.delay)
        return [0.5 * t]


class HangInWorker:
    """A guess x(t) that hangs (or kills its process) anywhere but in the test's process."""

    def __init__(self, crash: bool = False) -> None:
        self.parent, self.crash = os.getpid(), crash

    def __call__(self, t):
        if os.getpid() != self.parent:
            if self.crash:
                os._exit(9)
            time.sleep(600)
        return [0.5 * t]


@pytest.mark.parametrize("workers", [1, 2])
def test_a_hanging_start_is_killed_and_counted_the_search_goes_on(workers, processes_before):
    from ocpkit._proctree import descendants

    t0 = time.perf_counter()
    ms = multistart(double_well(), TR, 4, seed=0, workers=workers, guess={"x": HangInWorker()},
                    start_timeout=2.0, progress=False)
    assert time.perf_counter() - t0 < 40
    assert [(f.start, f.kind) for f in ms.failures] == [(0, "timeout")]
    assert "time limit of 2 s" in ms.failures[0].reason
    assert ms.solutions[0] is None and all(s.success for s in ms.solutions[1:])
    assert sum(o.count for o in ms.optima) == 3
    # the killed worker and the others are gone
    assert not set(descendants(os.getpid())) - processes_before


def test_a_crashing_start_is_a_failure_with_its_reason(processes_before):
    from ocpkit._proctree import descendants

    ms = multistart(double_well(), TR, 3, seed=0, workers=1,
                    guess={"x": HangInWorker(crash=True)}, progress=False)
    assert [(f.start, f.kind) for f in ms.failures] == [(0, "crashed")]
    assert "exit code 9" in ms.failures[0].reason
    assert all(s.success for s in ms.solutions[1:])
    assert not set(descendants(os.getpid())) - processes_before


@pytest.mark.parametrize("kwargs, error, match", [
    ({"n": 0}, ValueError, "`n` must be >= 1"),
    ({"spread": -0.1}, ValueError, "`spread` must be finite and >= 0"),
    ({"guess": {"x": np.zeros((7, 1))}}, DimensionError,
     r"`guess\['x'\]` must have shape \(11, 1\)"),
    ({"scheduler": 42}, OptionError, "`scheduler` must be an address"),
    ({"scheduler": "tcp://nowhere"}, OptionError, "`scheduler` must be an address"),
    ({"workers": 0}, ValueError, "`workers` must be >= 1"),
    ({"start_timeout": 0}, ValueError, "`start_timeout` must be finite and > 0"),
])
def test_bad_input_names_its_argument(kwargs, error, match):
    args = {"n": 4, **kwargs}
    with pytest.raises(error, match=match):
        multistart(double_well(), TR, progress=False, **args)


def test_unreachable_scheduler_is_a_clear_error_within_10_s():
    t0 = time.perf_counter()
    with pytest.raises(OptionError, match=r"`scheduler` 'tcp://127\.0\.0\.1:9' is not reachable"):
        multistart(double_well(), TR, 4, scheduler="tcp://127.0.0.1:9")
    assert time.perf_counter() - t0 < 10


def test_a_port_that_is_no_dask_scheduler_is_a_clear_error_within_10_s():
    import socket

    with socket.create_server(("127.0.0.1", 0)) as server:  # accepts, never speaks
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        t0 = time.perf_counter()
        with pytest.raises(OptionError, match="accepts connections but no Dask scheduler answers"):
            multistart(double_well(), TR, 4, scheduler=address)
        assert time.perf_counter() - t0 < 10


def test_p1_lists_both_passages():
    from ocpkit.bench.reference import p1_ocp

    ms = multistart(p1_ocp(), MultipleShooting(N=50, integrator="euler"), 6, seed=0, workers=2,
                    progress=False)
    tfs = sorted(round(o.tf, 4) for o in ms.optima)
    assert tfs == [14.5959, 14.652]
    assert ms.best.tf == pytest.approx(14.5959,
                                       abs=1e-4) and ms.best.cost == pytest.approx(18.967733,
                                                                                   abs=1e-5)
    # the left passage: the path goes north-west of the obstacle at (2.5, 2.5)
    left = ms.best.x[np.argmin(np.abs(ms.best.x[:, 0] - 2.5))]
    assert left[1] > 2.5
    # the figure: both paths in the plane, the obstacle, units, the legend outside
    from ocpkit.plotting import plot_optima
    from tests.test_figures import assert_legend_outside, assert_units, legend_texts

    fig = plot_optima(ms, obstacles=[(2.5, 2.5, 0.4)])
    (ax,) = fig.axes
    texts = legend_texts(ax)
    assert texts[0] == "obstacle" and len(texts) == 3
    assert texts[1].startswith("optimum 0: J = 18.967733, tf = 14.5959 s")
    assert texts[2].startswith("optimum 1: J = 19.072902, tf = 14.6520 s")
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    assert_units(fig)
    assert_legend_outside(fig, ax)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_optima_as_local_workers():
    distributed = pytest.importorskip("distributed")
    ocp = double_well()
    local = multistart(ocp, TR, 8, seed=5, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        on_dask = multistart(ocp, TR, 8, seed=5, scheduler=cluster.scheduler_address,
                             progress=False)
    assert on_dask.where.startswith("dask")
    assert [(o.cost, o.starts) for o in on_dask.optima] == [(o.cost,
                                                             o.starts) for o in local.optima]


def test_plot_optima_overlays_the_optima_labelled_with_units():
    from ocpkit.plotting import plot_optima

    ms = multistart(double_well(), TR, 6, seed=3, workers=1, progress=False)
    fig = plot_optima(ms, units={"x": "m"})
    (ax,) = fig.axes
    lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    assert len(lines) == len(ms.optima) == 2
    for k, (ln, o) in enumerate(zip(lines, ms.optima)):
        assert ln.get_label().startswith(f"optimum {k}: J = {o.cost:.6f}")
        np.testing.assert_array_equal(ln.get_ydata(), o.solution.x[:, 0])
    assert ax.get_ylabel() == "x [m]" and ax.get_xlabel() == "t [s]"
    from tests.test_figures import assert_legend_outside

    assert_legend_outside(fig, ax)
    with pytest.raises(Exception, match="unknown state 'y'"):
        plot_optima(ms, xy=("x", "y"))


def test_trajectory_double_well_in_two_phases():
    from ocpkit.ocp import Trajectory

    model = Model(states=["x"], controls=["u"], ode=lambda x, u, p: u["u"])
    first, second = OCP(model, horizon=0.5), OCP(model, horizon=0.5)
    first.initial_state([0.0])
    first.minimize(running=lambda x, u: u["u"] ** 2)
    second.minimize(running=lambda x, u: u["u"] ** 2,
                    terminal=lambda xf, tf: (xf["x"] ** 2 - 1) ** 2 + TILT * xf["x"])
    traj = Trajectory([first, second])
    ms = multistart(traj, MultipleShooting(N=5, integrator="euler"), 10, seed=3, workers=2,
                    progress=False)
    assert not ms.failures
    assert [o.cost for o in ms.optima] == pytest.approx([j for _, j in _wells()], abs=1e-7)
    left = tuple(i for i, s in enumerate(ms.solutions) if s.x[-1, 0] < 0)
    assert ms.optima[0].starts == left and sum(o.count for o in ms.optima) == 10
    assert ms.solutions[0].cost == pytest.approx(traj.solve(MultipleShooting(N=5,
                                                                             integrator="euler")).cost,
                                                 abs=1e-12)
