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
