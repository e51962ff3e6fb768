"""Figures a reader can read: units on every axis, a legend entry for every kind of drawn
element, legends outside the data area, and bench figures without piled-up labels.
"""

import re

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from ocpkit.bench import report  # noqa: E402
from ocpkit.controllers import LQR, simulate  # noqa: E402
from ocpkit.dynamics import DoubleIntegrator, PlanarQuadrotor, Unicycle, WindField, rollout  # noqa: E402
from ocpkit.plotting import (  # noqa: E402
    plot_controls,
    plot_plan_paths,
    plot_quadrotor_paths,
    plot_rollout_paths,
    plot_rollouts,
)

UNIT = re.compile(r"\[[^\]]+\]$")


def legend_texts(ax):
    legend = ax.get_legend()
    assert legend is not None, "no legend"
    return [t.get_text() for t in legend.get_texts()]


def assert_legend_outside(fig, ax):
    fig.draw_without_rendering()
    box = ax.get_legend().get_window_extent()
    data = ax.get_window_extent()
    assert box.x0 >= data.x1 - 1, "the legend overlaps the axes"  # right of the data area
    width = fig.get_size_inches()[0] * fig.dpi
    assert box.x1 <= width + 1, "the legend is cut off at the figure's edge"


def assert_units(fig):
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                assert UNIT.search(label), f"no unit in axis label {label!r}"


@pytest.fixture(scope="module")
def unicycle_rollouts():
    K = 50
    u = np.column_stack([np.ones(K), np.sin(np.linspace(0, 2 * np.pi, K))])
    nominal = rollout(Unicycle(), [0, 0, 0], u, 0.02)
    noisy = rollout(Unicycle(), [0, 0, 0], u, 0.02, n_rollouts=4, noise_std=[0.01, 0.01, 0.001],
                    seed=0)
    return nominal, noisy


def test_rollout_figures(unicycle_rollouts):
    nominal, noisy = unicycle_rollouts
    fig = plot_rollouts(noisy, nominal=nominal)
    assert [a.get_ylabel() for a in fig.axes] == ["x [m]", "y [m]", "th [rad]"]
    assert fig.axes[-1].get_xlabel() == "t [s]"
    assert legend_texts(fig.axes[0]) == ["rollouts (4)", "noise-free"]
    assert_legend_outside(fig, fig.axes[0])
    fig = plot_rollout_paths(noisy, "x", "y", nominal=nominal)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    assert legend_texts(ax) == ["rollouts (4)", "final states", "noise-free"]
    assert_legend_outside(fig, ax)


def test_controls_label_their_bounds_and_take_units():
    di = DoubleIntegrator()
    t = np.linspace(0, 1, 11)
    fig = plot_controls(t, np.ones((10, 2)), di.control_names, bounds=di.control_bounds,
                        bound_label="a_max bound (not applied)")
    assert [a.get_ylabel() for a in fig.axes] == ["ax [m/s²]", "ay [m/s²]"]
    for ax in fig.axes:
        assert legend_texts(ax) == ["control", "a_max bound (not applied)"]
        assert_legend_outside(fig, ax)
    fig = plot_controls(t, np.ones(10), ["force"], units={"force": "kN"})
    assert fig.axes[0].get_ylabel() == "force [kN]"


def test_plan_paths_legend_names_obstacle_footprint_heading():
    from ocpkit.bench.reference import P1_OBSTACLE, p1_guess, p1_ocp
    from ocpkit.ocp import MultipleShooting

    sol = p1_ocp(1.0).solve(MultipleShooting(N=20, integrator="euler"), guess=p1_guess("right"))
    fig = plot_plan_paths({"right": sol}, heading="th", obstacles=[P1_OBSTACLE[:3]],
                          footprint=P1_OBSTACLE[3])
    ax = fig.axes[0]
    assert_units(fig)
    assert legend_texts(ax) == ["obstacle", "right", "nodes",
                                "robot footprint (r = 0.1 m), every 5th node",
                                "heading th (arrows)"]
    assert_legend_outside(fig, ax)


def test_quadrotor_paths_legend_names_wind_vehicle_goal():
    quad = PlanarQuadrotor()
    uh = quad.hover_thrust
    hover = [1.0, 0.0, 5.0, 0.0, 0.0, 0.0]
    sim = simulate(quad, LQR(quad, hover, [uh, uh], np.eye(6), np.eye(2)), hover, 0.1, 20,
                   disturbance=WindField.homework(), disturbance_mode="after_step")
    fig = plot_quadrotor_paths({"plan": sim}, obstacle=(5.0, 5.0, 1.5), margin=3.0,
                               wind=WindField.homework(), goal=(10, 7), dashed=["plan"])
    ax = fig.axes[0]
    assert_units(fig)
    assert legend_texts(ax) == ["wind (longest arrow: one grid cell)", "obstacle",
                                "planning margin 3 m", "plan",
                                "vehicle (2 l = 2 m), every 10 points", "goal"]
    assert_legend_outside(fig, ax)  # the legend hides neither the path's end nor the goal


def _captured(monkeypatch, plot, records, tmp_path):
    figures = []
    monkeypatch.setattr(report, "_save", lambda fig, path: figures.append(fig) or path)
    plot(records, tmp_path / "f.png")
    (fig,) = figures
    fig.draw_without_rendering()
    return fig


def _records():
    rows = []
    for m, scale in (("ms-rk4", 1.0), ("dc-radau3", 1.3)):
        for N in (20, 50, 100):
            r = dict.fromkeys(report.RECORD_FIELDS)
            r.update(problem="p", method=m, N=N, solver="ipopt", success=True, status="ok",
                     solve_time=1e-3 * scale * N / 20, objective_rel_error=2e-8 * N / 20 * scale)
            rows.append(r)
    return rows


def _tick_labels(axis):
    lo, hi = sorted(axis.get_view_interval())
    return [t.get_text() for t in axis.get_ticklabels()
            if t.get_text() and lo <= t.get_position()[axis.axis_name == "y"] <= hi]


def test_pareto_sizes_markers_by_N_instead_of_text_labels(monkeypatch, tmp_path):
    fig = _captured(monkeypatch, report.plot_pareto, _records(), tmp_path)
    ax = fig.axes[0]
    assert len(ax.texts) == 0  # no "N=..." annotations to overlap
    sizes = sorted({float(c.get_sizes()[0]) for c in ax.collections})
    assert len(sizes) == 3 and sizes[0] < sizes[1] < sizes[2]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"N = 20", "N = 50", "N = 100", "ms-rk4", "dc-radau3", "ipopt",
            "non-dominated cases"} <= set(labels)
    # both axes span about one decade: each still carries at least two tick labels
    assert len(_tick_labels(ax.xaxis)) >= 2 and len(_tick_labels(ax.yaxis)) >= 2


def test_time_vs_N_log_axes_have_two_tick_labels(monkeypatch, tmp_path):
    fig = _captured(monkeypatch, report.plot_time_vs_N, _records(), tmp_path)
    ax = fig.axes[0]
    assert _tick_labels(ax.xaxis) == ["20", "50", "100"]
    assert len(_tick_labels(ax.yaxis)) >= 2


# -- plot_solution: any model, any solution (issue 24) -------------------------------------
CARTPOLE_UNITS = {"p": "m", "theta": "rad", "v": "m/s", "omega": "rad/s", "F": "N"}


def test_plot_solution_draws_every_state_and_control_of_a_user_model():
    from ocpkit.ocp import DirectCollocation
    from ocpkit.plotting import plot_solution
    from tests._cartpole import swing_up

    ocp = swing_up()
    sol = ocp.solve(DirectCollocation(N=20))
    assert ocp.bounds() == {"p": (-2.0, 2.0), "F": (-20.0, 20.0)}
    fig = plot_solution(sol, resimulate=True, bounds=ocp.bounds(), units=CARTPOLE_UNITS)
    assert [a.get_ylabel() for a in fig.axes] == ["p [m]", "theta [rad]", "v [m/s]",
                                                  "omega [rad/s]", "F [N]"]
    assert fig.axes[-1].get_xlabel() == "t [s]"
    assert_units(fig)
    assert legend_texts(fig.axes[0]) == ["collocation polynomial", "nodes",
                                         "re-simulation (cvodes)", "bound"]
    assert legend_texts(fig.axes[1]) == ["collocation polynomial", "nodes",
                                         "re-simulation (cvodes)"]
    assert legend_texts(fig.axes[4]) == ["control (collocation polynomial)", "bound"]
    for ax in fig.axes:
        assert_legend_outside(fig, ax)
    # The curve is the collocation polynomial: through the nodes, and x_at between them.
    curve, nodes, resim = fig.axes[1].lines[:3]
    np.testing.assert_allclose(nodes.get_ydata(), sol.x[:, 1], atol=0)
    np.testing.assert_allclose(curve.get_ydata()[::8], sol.x[:, 1], atol=1e-9)
    np.testing.assert_allclose(curve.get_ydata(), sol.x_at(curve.get_xdata())[:, 1], atol=0)
    # The re-simulation ends where the plan does, within the verdict's final miss.
    assert abs(resim.get_ydata()[-1] - sol.x[-1, 1]) <= sol.verdict.final_error + 1e-12
    bound_y = sorted(line.get_ydata()[0] for line in fig.axes[4].lines[1:])
    assert bound_y == [-20.0, 20.0]
    # Without units, the axes carry the names; a bound named after nothing is refused.
    bare = plot_solution(sol)
    assert bare.axes[-1].get_ylabel() == "F"
    with pytest.raises(Exception, match="`bounds` names 'q'"):
        plot_solution(sol, bounds={"q": (0.0, 1.0)})


def test_plot_solution_marks_the_phases_of_a_trajectory():
    from ocpkit.dynamics import Model
    from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting, Trajectory
    from ocpkit.plotting import plot_solution

    di = Model(states=["pos", "vel"], controls=["force"],
               ode=lambda x, u, p: [x["vel"], u["force"]], control_bounds={"force": (-1, 1)})
    a = OCP(di, horizon=FreeTime(guess=1.0, lower=0.1, upper=5.0))
    a.initial_state([0.0, 0.0])
    a.final_state(pos=0.5)
    a.minimize(terminal=lambda xf, tf: tf)
    b = OCP(di, horizon=FreeTime(guess=1.0, lower=0.1, upper=5.0))
    b.final_state([1.0, 0.0])
    b.minimize(terminal=lambda xf, tf: tf)
    tsol = Trajectory([a, b]).solve([DirectCollocation(N=4), MultipleShooting(N=6)])
    assert tsol.success and tsol.start_times[1] == pytest.approx(1.0, abs=1e-6)
    fig = plot_solution(tsol, units={"force": "N"})
    assert [a.get_ylabel() for a in fig.axes] == ["pos [m]", "vel [m/s]", "force [N]"]
    assert_units(fig)
    assert legend_texts(fig.axes[0]) == ["collocation polynomial", "nodes",
                                         "integrator between nodes", "phase junction"]
    assert legend_texts(fig.axes[2]) == ["control (collocation polynomial)",
                                         "control (piecewise constant)", "phase junction",
                                         "bound"]
    junction = [ln for ln in fig.axes[0].lines if ln.get_label() == "phase junction"]
    assert junction[0].get_xdata()[0] == pytest.approx(tsol.start_times[1])
    for ax in fig.axes:
        assert_legend_outside(fig, ax)
