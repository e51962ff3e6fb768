"""plot_quadrotor_paths: what it draws (headless), and the Controller protocol check."""

import numpy as np

from ocpkit.controllers import LQR, Controller, GainScheduledLQR, simulate
from ocpkit.dynamics import PlanarQuadrotor, WindField
from ocpkit.plotting import plot_quadrotor_paths


def test_quadrotor_paths_figure(tmp_path):
    quad = PlanarQuadrotor()
    uh = quad.hover_thrust
    hover = [1.0, 0.0, 5.0, 0.0, 0.0, 0.0]
    lqr = LQR(quad, hover, [uh, uh], np.eye(6), np.eye(2))
    wind = WindField.homework()
    sim = simulate(quad, lqr, hover, 0.1, 20, disturbance=wind, disturbance_mode="after_step")
    fig = plot_quadrotor_paths({"nominal": sim, "again": sim}, obstacle=(5.0, 5.0, 1.5),
                               margin=3.0, wind=wind, every=10, goal=(10, 7), dashed=["nominal"])
    ax = fig.axes[0]
    # Per path: the path, then at points 0, 10, 20 a body bar and two rotor posts.
    assert len(ax.lines) == 2 * (1 + 3 * 3) + 1
    assert ax.lines[0].get_linestyle() == "--" and ax.lines[10].get_linestyle() == "-"
    bar = ax.lines[1].get_xydata()
    np.testing.assert_allclose(np.diff(bar, axis=0), [[2.0, 0.0]], atol=1e-12)   # 2 l, level
    assert [type(p).__name__ for p in ax.patches] == ["Circle", "Circle"]
    assert ax.patches[0].get_radius() == 1.5 and ax.patches[1].get_radius() == 3.0
    (quiver,) = ax.collections
    assert quiver.N == wind.xs.size * wind.ys.size
    fig.savefig(tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 1000


def test_controllers_satisfy_the_protocol():
    quad = PlanarQuadrotor()
    uh = quad.hover_thrust
    lqr = LQR(quad, np.zeros(6), [uh, uh], np.eye(6), np.eye(2))
    assert isinstance(lqr, Controller)
    assert isinstance(lambda t, x: x, Controller)      # any callable (t, x) -> u
    assert not isinstance(np.zeros(3), Controller)
    assert GainScheduledLQR.vectorized and LQR.vectorized
