"""`rollout`: the spec's P2 numbers, vectorized against a per-rollout loop, seeds, bad input."""

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import DoubleIntegrator, Model, PlanarQuadrotor, Unicycle, rollout
from ocpkit.errors import DimensionError, OCPDefinitionError

K = 100
DT = 0.01
S = np.sin(np.linspace(0, 2 * np.pi, K))
C = np.cos(np.linspace(0, 2 * np.pi, K))
U_TURTLE = np.column_stack([np.ones(K), S])
U_DI = np.column_stack([S, C])
STD_TURTLE = [0.01, 0.01, 0.001]


def test_turtlebot_noise_free_final_state_matches_spec():
    ro = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT)
    np.testing.assert_allclose(ro.final[0], [0.98168, 0.15433, 0.0], atol=1e-5)
    assert ro.x.shape == (1, K + 1, 3) and ro.u.shape == (1, K, 2) and ro.t.shape == (K + 1,)
    assert ro.t[-1] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "clip, expected",
    [(False, [0.15594, 0.00495, 0.0, 0.0100]), (True, [0.10252, 0.00241, 0.0, 0.00486])],
)
def test_double_integrator_noise_free_final_state_matches_spec(clip, expected):
    ro = rollout(DoubleIntegrator(), np.zeros(4), U_DI, DT, clip=clip)
    np.testing.assert_allclose(ro.final[0], expected, atol=1e-5)
    if clip:
        assert np.abs(ro.u).max() == pytest.approx(0.5)


def test_homework_legacy_seed_reproduces_spec_mean_and_std():
    ro = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, n_rollouts=10,
                 noise_std=STD_TURTLE, rng=np.random.RandomState(0))
    final = ro.final
    np.testing.assert_allclose(final.mean(0), [0.9774, 0.1166, -0.0043], atol=5e-5)
    np.testing.assert_allclose(final.std(0), [0.080, 0.126, 0.010], atol=5e-4)


def test_legacy_draw_order_is_per_rollout_then_per_step():
    # The homework's loop: for each rollout, for each step, x = f(x, u) + normal(0, std).
    np.random.seed(0)
    std = np.array(STD_TURTLE)
    F = Unicycle().discretize(DT)
    finals = []
    for _ in range(10):
        x = np.zeros(3)
        for k in range(K):
            x = np.asarray(F(x, U_TURTLE[k])).ravel() + np.random.normal(0, std)
        finals.append(x)
    ro = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, n_rollouts=10,
                 noise_std=std, rng=np.random.RandomState(0))
    np.testing.assert_allclose(ro.final, np.array(finals), atol=1e-12)


@pytest.mark.parametrize("method", ["euler", "rk4"])
@pytest.mark.parametrize("model_cls", [Unicycle, PlanarQuadrotor])
def test_vectorized_equals_per_rollout_loop_with_same_noise(model_cls, method):
    model = model_cls()
    R, steps, dt = 7, 30, 0.02
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=(R, model.nx)) + (np.r_[0, 0, 5, 0, 0, 0] if model.nx == 6 else 0)
    u = rng.uniform(1, 2, size=(steps, model.nu)) * (10 if model.nx == 6 else 1)
    w = rng.normal(size=(R, steps, model.nx)) * 0.01
    ro = rollout(model, x0, u, dt, n_rollouts=R, noise=w, method=method)
    F = model.discretize(dt, method)
    for r in range(R):
        x = x0[r]
        for k in range(steps):
            x = np.asarray(F(x, u[k])).ravel() + w[r, k]
            np.testing.assert_allclose(ro.x[r, k + 1], x, rtol=0, atol=1e-12)


def test_same_seed_same_draw_other_seed_differs():
    kw = dict(n_rollouts=5, noise_std=STD_TURTLE)
    a = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, seed=11, **kw)
    b = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, seed=11, **kw)
    c = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, seed=12, **kw)
    d = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, rng=np.random.default_rng(11), **kw)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.x, d.x)
    assert np.abs(a.x - c.x).max() > 1e-3


def test_zero_noise_std_equals_noise_free():
    a = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, n_rollouts=3, noise_std=0.0, seed=1)
    b = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT)
    np.testing.assert_allclose(a.x, np.broadcast_to(b.x, a.x.shape), atol=1e-15)


def test_closed_loop_vectorized_and_scalar_callables_agree():
    model = DoubleIntegrator()
    gain = np.array([[1.0, 0, 1.5, 0], [0, 1.0, 0, 1.5]])

    def vec(t, X):
        return -X @ gain.T

    def scalar(t, x):
        assert x.shape == (4,)
        return -gain @ x

    x0 = np.array([[1.0, -1.0, 0, 0], [0.5, 0.2, 0.1, 0.0]])
    a = rollout(model, x0, vec, 0.05, steps=200, n_rollouts=2)
    b = rollout(model, x0, scalar, 0.05, steps=200, n_rollouts=2, vectorized=False)
    np.testing.assert_allclose(a.x, b.x, atol=1e-14)
    assert np.abs(a.final).max() < 1e-3          # a stable feedback converges
    np.testing.assert_allclose(a.u[:, 0], -x0 @ gain.T)


def test_scalar_controller_declared_by_attribute():
    model = Unicycle()

    class Scalar:
        vectorized = False

        def __call__(self, t, x):
            return np.array([1.0, -x[2]])

    ro = rollout(model, [0, 0, 1.0], Scalar(), 0.1, steps=20)
    np.testing.assert_allclose(ro.final[0, 2], 0.9**20, rtol=1e-12)


def test_broadcast_control_and_clipping_in_closed_loop():
    ro = rollout(DoubleIntegrator(), np.zeros(4), lambda t, X: [2.0, -2.0], 0.1, steps=10,
                 n_rollouts=3, clip=True)
    np.testing.assert_allclose(ro.u, np.broadcast_to([0.5, -0.5], (3, 10, 2)))
    np.testing.assert_allclose(ro.final[:, 2], 0.5, atol=1e-12)


def test_params_override_and_constant_disturbance_in_dynamics():
    q = PlanarQuadrotor()
    hover = [q.hover_thrust] * 2
    x0 = [0, 0, 5, 0, 0, 0]
    ro = rollout(q, x0, np.tile(hover, (10, 1)), 0.1, disturbance=[0.3, 0.0])
    np.testing.assert_allclose(ro.final[0, 2], 5.0, atol=1e-12)   # hover holds height
    assert ro.final[0, 1] > 0.2                                  # wind pushes +x
    heavy = rollout(q, x0, np.tile(hover, (10, 1)), 0.1, params={"m": 3.0})
    assert heavy.final[0, 2] < 5.0 - 0.1


def test_after_step_disturbance_adds_dt_times_value():
    ro = rollout(DoubleIntegrator(), np.zeros(4), np.zeros((5, 2)), 0.1,
                 disturbance=np.array([1.0, 2.0]), disturbance_mode="after_step",
                 disturbance_states=("vx", "vy"))
    np.testing.assert_allclose(ro.x[0, :, 2], 0.1 * np.arange(6), atol=1e-14)
    np.testing.assert_allclose(ro.x[0, :, 3], 0.2 * np.arange(6), atol=1e-14)


def test_rollout_accessors_and_read_only():
    ro = rollout(Unicycle(), [0, 0, 0], U_TURTLE, DT, n_rollouts=2)
    assert ro.n_rollouts == 2 and ro.steps == K
    np.testing.assert_array_equal(ro.state("y"), ro.x[:, :, 1])
    np.testing.assert_array_equal(ro.control("om"), ro.u[:, :, 1])
    with pytest.raises(ValueError):
        ro.x[0, 0, 0] = 1.0
    with pytest.raises(OCPDefinitionError, match="did you mean"):
        ro.state("th_")


def _cart():
    return Model(["p", "v"], ["f"], lambda x, u, p: ca.vertcat(x["v"], u["f"]), name="cart")


GOOD = dict(model=Unicycle(), x0=[0, 0, 0], controls=U_TURTLE, dt=DT)


@pytest.mark.parametrize(
    "kwargs, exception, match",
    [
        ({"model": "unicycle"}, TypeError, "`model`"),
        ({"x0": [0, 0]}, DimensionError, r"`x0` must have shape \(3,\)"),
        ({"x0": [0, np.nan, 0]}, DimensionError, "`x0` must be finite"),
        ({"x0": np.zeros((2, 3)), "n_rollouts": 3}, DimensionError, "`x0`"),
        ({"controls": np.ones((K, 3))}, DimensionError, r"`controls` must have shape \(K, 2\)"),
        ({"controls": np.ones((0, 2))}, DimensionError, "at least one step"),
        ({"controls": "v=1"}, DimensionError, "`controls`"),
        ({"steps": 50}, DimensionError, "`steps` = 50"),
        ({"controls": lambda t, X: [1, 0]}, ValueError, "`steps` is required"),
        ({"dt": 0.0}, ValueError, "`dt` must be finite and > 0"),
        ({"dt": -0.1}, ValueError, "`dt`"),
        ({"n_rollouts": 0}, ValueError, "`n_rollouts` must be >= 1"),
        ({"n_rollouts": 2.5}, TypeError, "`n_rollouts` must be an integer"),
        ({"noise_std": [0.1, -0.1, 0]}, ValueError, "`noise_std` must be >= 0"),
        ({"noise_std": [0.1, 0.1]}, DimensionError, "`noise_std`"),
        ({"noise_std": 0.1, "seed": 1, "rng": np.random.default_rng(1)}, ValueError, "not both"),
        ({"noise_std": 0.1, "rng": 3}, TypeError, "`rng` must be"),
        ({"noise": np.zeros((1, K, 2))}, DimensionError, "`noise` must have shape"),
        ({"noise": np.zeros((1, K, 3)), "noise_std": 0.1}, ValueError, "not both"),
        ({"method": "rk45"}, OCPDefinitionError, "`method` must be one of"),
        ({"substeps": 0}, ValueError, "`substeps` must be >= 1"),
        ({"params": [1.0]}, DimensionError, r"`params` must have shape \(0,\)"),
        ({"model": PlanarQuadrotor(), "x0": np.zeros(6), "params": {"mass": 2}},
         OCPDefinitionError, "unknown parameter 'mass'"),
        ({"disturbance": [0.1, 0.1]}, OCPDefinitionError, "no disturbance inputs"),
        ({"disturbance_mode": "before"}, OCPDefinitionError, "`disturbance_mode` must be"),
        ({"disturbance": [0.1], "disturbance_mode": "after_step"}, OCPDefinitionError,
         "needs `disturbance_states`"),
        ({"disturbance": [0.1], "disturbance_mode": "after_step",
          "disturbance_states": ("vth",)}, OCPDefinitionError, "unknown state 'vth'"),
        ({"model": PlanarQuadrotor(), "x0": np.zeros(6), "disturbance": np.zeros((3, 2))},
         DimensionError, r"`disturbance` must have shape \(2,\) or \(100, 2\)"),
        ({"clip": "yes"}, TypeError, "`clip`"),
        ({"vectorized": False}, ValueError, "`vectorized` only applies"),
        ({"controls": lambda t, X: np.ones((5, 2)), "steps": 3}, DimensionError,
         r"must return shape \(1, 2\) or \(2,\).*vectorized=False"),
        ({"controls": lambda t, X: [np.nan, 0], "steps": 3}, DimensionError, "non-finite"),
        ({"model": _cart(), "x0": [0, 0], "controls": np.ones((4, 1)),
          "disturbance": lambda t, X: np.ones((1, 3)), "disturbance_mode": "after_step",
          "disturbance_states": ("v",)}, DimensionError, r"`disturbance` must give shape"),
    ],
)
def test_bad_input_is_rejected_naming_the_argument(kwargs, exception, match):
    args = {**GOOD, **kwargs}
    with pytest.raises(exception, match=match):
        rollout(args.pop("model"), args.pop("x0"), args.pop("controls"), args.pop("dt"), **args)


def test_single_control_model_accepts_1d_controls():
    ro = rollout(_cart(), [0.0, 0.0], np.ones(10), 0.1)
    np.testing.assert_allclose(ro.final[0], [0.45, 1.0], atol=1e-12)
