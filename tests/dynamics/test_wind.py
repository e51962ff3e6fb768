"""`WindField`: interpolation, the homework's GP sample, and P3's open-loop numbers."""

import json
from pathlib import Path

import numpy as np
import pytest

from ocpkit.dynamics import DoubleIntegrator, PlanarQuadrotor, Unicycle, WindField, rollout
from ocpkit.errors import DimensionError, OCPDefinitionError

DATA = Path(__file__).parent / "data"


@pytest.fixture
def field():
    rng = np.random.default_rng(5)
    xs = np.array([0.0, 1.0, 3.0, 4.0])
    ys = np.array([-1.0, 0.0, 2.0])
    return WindField(xs, ys, rng.normal(size=(4, 3)), rng.normal(size=(4, 3)))


def test_exact_at_grid_points(field):
    PX, PY = np.meshgrid(field.xs, field.ys, indexing="ij")
    w = field.wind(PX, PY)
    assert w.shape == (4, 3, 2)
    np.testing.assert_allclose(w[..., 0], field.wx, atol=1e-15)
    np.testing.assert_allclose(w[..., 1], field.wy, atol=1e-15)


def test_zero_outside_the_grid(field):
    px = np.array([-0.01, 4.01, 2.0, 2.0, -5.0])
    py = np.array([0.0, 0.0, -1.01, 2.01, 10.0])
    np.testing.assert_array_equal(field.wind(px, py), np.zeros((5, 2)))


def test_linear_along_edges_and_bilinear_inside(field):
    # Along x between grid points at a grid y: linear.
    t = np.linspace(0, 1, 7)
    w = field.wind(1.0 + 2.0 * t, np.zeros_like(t))[:, 0]
    np.testing.assert_allclose(w, (1 - t) * field.wx[1, 1] + t * field.wx[2, 1], atol=1e-14)
    # The cell centre is the mean of its four corners.
    centre = field.wind(2.0, 1.0)
    np.testing.assert_allclose(centre[1], field.wy[1:3, 1:3].mean(), atol=1e-14)


def test_matches_scipy_regular_grid_interpolator(field):
    interp = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(0)
    p = rng.uniform([-1, -2], [5, 3], size=(500, 2))
    for c, grid in enumerate((field.wx, field.wy)):
        ref = interp.RegularGridInterpolator(
            (field.xs, field.ys), grid, bounds_error=False, fill_value=0.0
        )(p)
        np.testing.assert_allclose(field.wind(p[:, 0], p[:, 1])[:, c], ref, atol=1e-13)


def test_homework_field_is_the_legacy_gp_draw():
    xs, ys = np.arange(-3, 15), np.arange(3, 10)
    PX, PY = np.meshgrid(xs, ys, indexing="ij")
    pts = np.column_stack([PX.ravel(), PY.ravel()])
    K = np.exp(-((pts[:, None] - pts[None]) ** 2).sum(-1) / 16)
    np.random.seed(1)
    wx, wy = np.random.multivariate_normal(np.zeros(len(pts)), K, 2)
    f = WindField.homework()
    assert f.wx.shape == (18, 7)
    np.testing.assert_allclose(f.wx, wx.reshape(18, 7), atol=1e-12)
    np.testing.assert_allclose(f.wy, wy.reshape(18, 7), atol=1e-12)
    np.testing.assert_allclose(f.wind(xs[3], ys[2]), [wx[3 * 7 + 2], wy[3 * 7 + 2]])


def test_gp_seed_reproducible_and_rng_kinds():
    a = WindField.gaussian_process([0, 1, 2], [0, 1], seed=4)
    b = WindField.gaussian_process([0, 1, 2], [0, 1], rng=np.random.default_rng(4))
    c = WindField.gaussian_process([0, 1, 2], [0, 1], seed=5)
    np.testing.assert_array_equal(a.wx, b.wx)
    assert np.abs(a.wx - c.wx).max() > 1e-3
    with pytest.raises(TypeError, match="`rng` must be"):
        WindField.gaussian_process([0, 1], [0, 1], rng=4)


def test_p3_open_loop_with_homework_wind_matches_spec():
    plan = json.loads((DATA / "p3_nominal_plan.json").read_text())
    u = np.array(plan["u"])
    ro = rollout(PlanarQuadrotor(), plan["x0"], u, plan["tf"] / len(u),
                 disturbance=WindField.homework(), disturbance_mode="after_step")
    traj = ro.x[0]
    final_error = np.linalg.norm(traj[-1] - plan["x_goal"])
    closest = np.hypot(traj[:, 0] - 5, traj[:, 2] - 5).min()
    assert final_error == pytest.approx(8.58, abs=0.005)
    assert closest == pytest.approx(1.84, abs=0.005)
    # Without wind the plan reaches its goal.
    calm = rollout(PlanarQuadrotor(), plan["x0"], u, plan["tf"] / len(u))
    assert np.linalg.norm(calm.final[0] - plan["x_goal"]) < 1e-6


def test_dynamics_mode_uses_the_model_disturbance_inputs():
    # With Euler and wind at the step's start, "dynamics" mode equals adding dt * wind
    # at the old position: check against a hand loop.
    q = PlanarQuadrotor()
    f = WindField.homework()
    x0 = np.array([[2.0, 0.5, 5.0, 0.0, 0.1, 0.0], [4.0, 0.0, 8.0, 0.2, 0.0, 0.0]])
    u = np.full((20, 2), q.hover_thrust)
    ro = rollout(q, x0, u, 0.05, n_rollouts=2, disturbance=f)
    F = q.discretize(0.05)
    for r in range(2):
        x = x0[r]
        for k in range(20):
            w = f.wind(x[0], x[2])
            x = np.asarray(F(x, u[k])).ravel()
            x[[1, 3]] += 0.05 * w
        np.testing.assert_allclose(ro.final[r], x, atol=1e-12)


def test_after_step_with_other_velocity_names():
    f = WindField([0, 10], [0, 10], np.ones((2, 2)), np.zeros((2, 2)))
    ro = rollout(DoubleIntegrator(), [1, 1, 0, 0], np.zeros((10, 2)), 0.1,
                 disturbance=f, disturbance_mode="after_step")
    np.testing.assert_allclose(ro.final[0, 2], 1.0, atol=1e-14)


@pytest.mark.parametrize(
    "kwargs, exception, match",
    [
        ({"wx": np.zeros((3, 2))}, DimensionError, r"transpose it"),
        ({"wy": np.zeros((2, 2))}, DimensionError, r"`wy` must have shape"),
        ({"xs": [0, 0, 1]}, DimensionError, "strictly increasing"),
        ({"ys": [1.0]}, DimensionError, "at least 2 points"),
        ({"wx": np.full((2, 3), np.nan)}, DimensionError, "finite"),
        ({"position": "xy"}, DimensionError, "`position` must be two state names"),
    ],
)
def test_bad_field_input(kwargs, exception, match):
    args = dict(xs=[0, 1], ys=[0, 1, 2], wx=np.zeros((2, 3)), wy=np.zeros((2, 3)))
    args.update(kwargs)
    with pytest.raises(exception, match=match):
        WindField(args.pop("xs"), args.pop("ys"), args.pop("wx"), args.pop("wy"), **args)


def test_as_disturbance_needs_the_named_states():
    f = WindField([0, 1], [0, 1], np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(OCPDefinitionError, match="unknown state 'vx'"):
        rollout(Unicycle(), [0, 0, 0], np.zeros((3, 2)), 0.1, disturbance=f,
                disturbance_mode="after_step")
