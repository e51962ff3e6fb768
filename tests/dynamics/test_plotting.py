"""Rollout figures of `ocpkit.plotting`: what is drawn, not how it looks."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402

from ocpkit.dynamics import DoubleIntegrator, Unicycle, rollout  # noqa: E402
from ocpkit.errors import DimensionError, OCPDefinitionError  # noqa: E402
from ocpkit.plotting import plot_controls, plot_rollout_paths, plot_rollouts  # noqa: E402

K = 50
U = np.column_stack([np.ones(K), np.sin(np.linspace(0, 2 * np.pi, K))])


@pytest.fixture(scope="module")
def ensemble():
    model = Unicycle()
    nominal = rollout(model, [0, 0, 0], U, 0.02)
    noisy = rollout(model, [0, 0, 0], U, 0.02, n_rollouts=4, noise_std=[0.01, 0.01, 0.001],
                    seed=0)
    return nominal, noisy


def test_plot_rollouts_draws_one_line_per_rollout_and_the_nominal(ensemble, tmp_path):
    nominal, noisy = ensemble
    fig = plot_rollouts(noisy, names=["x", "th"], nominal=nominal)
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert len(axes) == 2 and axes[1].get_ylabel() == "th [rad]"
    lines = axes[1].get_lines()
    assert len(lines) == 5
    np.testing.assert_allclose(lines[2].get_ydata(), noisy.x[2, :, 2])
    np.testing.assert_allclose(lines[-1].get_ydata(), nominal.x[0, :, 2])
    assert lines[-1].get_linewidth() > lines[0].get_linewidth()
    fig.savefig(tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 1000


def test_plot_rollouts_into_given_axes(ensemble):
    _, noisy = ensemble
    fig = Figure()
    axes = fig.subplots(1, 3)
    assert plot_rollouts(noisy, ax=axes) is fig
    with pytest.raises(DimensionError, match="`ax` must hold 3 axes"):
        plot_rollouts(noisy, ax=axes[:2])
    with pytest.raises(OCPDefinitionError, match="unknown state 'z'"):
        plot_rollouts(noisy, names=["z"])
    with pytest.raises(DimensionError, match="`nominal` must have shape"):
        plot_rollouts(noisy, nominal=np.zeros((3, 3)))


def test_plot_rollout_paths(ensemble):
    nominal, noisy = ensemble
    fig = plot_rollout_paths(noisy, "x", "y", nominal=nominal.x[0])
    ax = fig.axes[0]
    lines = ax.get_lines()
    assert len(lines) == 4 + 1 + 1       # rollouts, end markers, nominal
    np.testing.assert_allclose(lines[0].get_xdata(), noisy.x[0, :, 0])
    np.testing.assert_allclose(lines[-1].get_ydata(), nominal.x[0, :, 1])


def test_plot_controls_with_bounds():
    model = DoubleIntegrator()
    ro = rollout(model, np.zeros(4), np.column_stack([np.ones(K), -np.ones(K)]), 0.1, clip=True)
    fig = plot_controls(ro.t, ro.u[0], model.control_names, bounds=model.control_bounds)
    assert [a.get_ylabel() for a in fig.axes] == ["ax [m/s²]", "ay [m/s²]"]
    stairs = fig.axes[0].patches[0]
    np.testing.assert_allclose(stairs.get_data().values, 0.5)
    np.testing.assert_allclose(stairs.get_data().edges, ro.t)
    bounds = sorted(line.get_ydata()[0] for line in fig.axes[1].get_lines())
    assert bounds == [-0.5, 0.5]
    # Step start times are accepted too.
    plot_controls(ro.t[:-1], ro.u[0], model.control_names)
    with pytest.raises(DimensionError, match="`u` must have shape"):
        plot_controls(ro.t, ro.u[0], ["ax"])
    with pytest.raises(DimensionError, match="`t` must have shape"):
        plot_controls(ro.t[:10], ro.u[0], model.control_names)
