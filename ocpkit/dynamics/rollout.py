"""`rollout`: simulate many trajectories of a model at once, with noise and disturbances.

All rollouts advance together: one vectorized evaluation of the model's step function per
time step (see `ocpkit.dynamics.vectorized`), never a Python loop over rollouts.

Noise draw order
----------------
Process noise is drawn once, before the first step, as one array
``rng.standard_normal((n_rollouts, steps, nx)) * noise_std``: rollout-major, then step,
then state. This is the order of the homework's per-rollout loop
(``for r: for k: x = f(x, u) + np.random.normal(0, std)``), so
``rng=np.random.RandomState(0)`` reproduces its numbers; a ``numpy.random.Generator``
(or ``seed``) is used the same way.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._resources import check_budget
from .._validation import (
    MAX_STEPS,
    as_vector,
    check_bool,
    check_int,
    check_name,
    check_positive,
    check_seed,
)
from ..errors import DimensionError
from .disturbance import step_disturbance
from .model import Model
from .vectorized import batch_function

__all__ = ["Rollout", "rollout"]

Controls = Union[ArrayLike, Callable[[float, NDArray[np.float64]], ArrayLike]]
RandomSource = Union[np.random.Generator, np.random.RandomState]


@dataclass(frozen=True)
class Rollout:
    """An ensemble of simulated trajectories on a common time grid.

    Attributes
    ----------
    t : ndarray, shape (K+1,)
        Times ``k * dt``.
    x : ndarray, shape (n_rollouts, K+1, nx)
        States; ``x[:, 0]`` is the initial state.
    u : ndarray, shape (n_rollouts, K, nu)
        Controls applied over each step (after clipping).
    state_names, control_names : tuple of str
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    u: NDArray[np.float64]
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]

    @property
    def n_rollouts(self) -> int:
        """Number of trajectories R."""
        return self.x.shape[0]

    @property
    def steps(self) -> int:
        """Number of steps K."""
        return self.u.shape[1]

    @property
    def final(self) -> NDArray[np.float64]:
        """Final states, shape (n_rollouts, nx)."""
        return self.x[:, -1]

    def state(self, name: str) -> NDArray[np.float64]:
        """State `name` over time, shape (n_rollouts, K+1)."""
        return self.x[:, :, check_name(name, self.state_names, "state")]

    def control(self, name: str) -> NDArray[np.float64]:
        """Control `name` over the steps, shape (n_rollouts, K)."""
        return self.u[:, :, check_name(name, self.control_names, "control")]

    def __repr__(self) -> str:
        from .._repr import short_names, short_vector, time_span

        return (f"Rollout(n_rollouts={self.n_rollouts}, steps={self.steps}, {time_span(self.t)}, "
                f"states={short_names(self.state_names)}, "
                f"final mean={short_vector(self.final.mean(axis=0))})")


def _params(model: Model, params: Any) -> NDArray[np.float64]:
    if params is None:
        return model.param_values.copy()
    if isinstance(params, Mapping):
        values = model.params
        for k, v in params.items():
            check_name(k, model.param_names, "parameter")
            values[k] = float(as_vector(v, 1, f"params[{k!r}]")[0])
        return np.array([values[k] for k in model.param_names], dtype=float)
    return as_vector(params, model.np, "params")


def warn_nonfinite(xs: NDArray[np.float64], t: NDArray[np.float64], dt: float) -> None:
    """Warn if the simulated states (K+1, nx, R) left the floats (overflow to inf, NaN)."""
    if np.isfinite(xs).all():
        return
    k = int(np.argmax(~np.isfinite(xs).reshape(xs.shape[0], -1).all(axis=1)))
    warnings.warn(
        f"the simulated state is not finite from step {k} (t = {t[k]:.6g}) on: the model "
        f"diverged or `dt` = {dt:g} is too long for it", RuntimeWarning, stacklevel=3,
    )


def _initial(model: Model, x0: ArrayLike, R: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(f"`x0` must be numeric, got {x0!r}") from None
    if arr.shape == (model.nx,):
        arr = np.broadcast_to(arr, (R, model.nx))
    elif arr.shape != (R, model.nx):
        raise DimensionError(
            f"`x0` must have shape ({model.nx},) or (n_rollouts, nx) = ({R}, {model.nx}), "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError("`x0` must be finite (it contains NaN or inf)")
    return np.array(arr)


def _open_loop(model: Model, controls: ArrayLike, steps: int | None, R: int):
    try:
        arr = np.asarray(controls, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(
            "`controls` must be an array (K, nu) or a callable (t, X) -> U, "
            f"got {type(controls).__name__}"
        ) from None
    nu = model.nu
    if arr.ndim == 1 and nu == 1:
        arr = arr[:, None]
    if arr.ndim == 2 and arr.shape[1] == nu:
        arr = np.broadcast_to(arr, (R,) + arr.shape)
    elif not (arr.ndim == 3 and arr.shape[0] == R and arr.shape[2] == nu):
        raise DimensionError(
            f"`controls` must have shape (K, {nu}) or (n_rollouts, K, {nu}) = "
            f"({R}, K, {nu}), got shape {arr.shape}"
        )
    if arr.shape[1] < 1:
        raise DimensionError("`controls` must have at least one step (K >= 1)")
    if steps is not None and steps != arr.shape[1]:
        raise DimensionError(
            f"`steps` = {steps} does not match the {arr.shape[1]} rows of `controls`"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError("`controls` must be finite")
    return arr, arr.shape[1]


def _noise(
    model: Model, R: int, K: int, noise_std: Any, noise: Any, seed: Any, rng: Any
) -> NDArray[np.float64] | None:
    seed = check_seed(seed)
    if seed is not None and rng is not None:
        raise ValueError("give `seed` or `rng`, not both")
    if rng is not None and not isinstance(rng, (np.random.Generator, np.random.RandomState)):
        raise TypeError(
            "`rng` must be a numpy.random.Generator or numpy.random.RandomState, "
            f"got {type(rng).__name__}"
        )
    if noise is not None:
        if noise_std is not None:
            raise ValueError("give `noise_std` or `noise`, not both")
        arr = np.asarray(noise, dtype=float)
        if arr.shape == (K, model.nx) and R == 1:
            arr = arr[None]
        if arr.shape != (R, K, model.nx):
            raise DimensionError(
                f"`noise` must have shape (n_rollouts, K, nx) = ({R}, {K}, {model.nx}), "
                f"got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise DimensionError("`noise` must be finite")
        return arr
    if noise_std is None:
        return None
    std = np.asarray(noise_std, dtype=float)
    if std.ndim == 0:
        std = np.full(model.nx, float(std))
    std = as_vector(std, model.nx, "noise_std")
    if np.any(std < 0):
        raise ValueError(f"`noise_std` must be >= 0, got {std.tolist()}")
    if rng is None:
        rng = np.random.default_rng(seed)
    return rng.standard_normal((R, K, model.nx)) * std


def _closed_loop(controls: Callable, vectorized: bool, nu: int):
    def evaluate(t: float, X: NDArray[np.float64]) -> NDArray[np.float64]:
        R = X.shape[0]
        if vectorized:
            U = np.asarray(controls(t, X.copy()), dtype=float)
        else:
            U = np.array([np.asarray(controls(t, X[r].copy()), dtype=float) for r in range(R)])
        if U.shape == (nu,) or (nu == 1 and U.shape in ((), (R,))):
            U = np.broadcast_to(U.reshape(-1, nu) if U.ndim else U.reshape(1, 1), (R, nu))
        elif U.shape != (R, nu):
            hint = (
                "; a controller that takes one state (nx,) at a time needs vectorized=False"
                if vectorized
                else ""
            )
            raise DimensionError(
                f"`controls(t, X)` must return shape ({R}, {nu}) or ({nu},), got shape "
                f"{U.shape}{hint}"
            )
        if not np.all(np.isfinite(U)):
            raise DimensionError(f"`controls(t, X)` returned non-finite values at t={t:g}")
        return U

    return evaluate



def check_rollout_memory(R: int, steps: int, nx: int, nu: int,
                         memory: int | None = None) -> None:
    """Refuse `rollout` arrays that pass the memory the system has (`ocpkit._resources`).

    The states ``(R, steps+1, nx)``, the noise ``(R, steps, nx)``, the controls
    ``(R, steps, nu)`` and a working copy of the states: 8 bytes each.

    Parameters
    ----------
    R : int
        Rollouts.
    steps : int
        Steps of each.
    nx, nu : int
        The model's states and controls.
    memory : int, optional
        The limit [bytes]; default what the system has available.

    Raises
    ------
    ValueError
        With the estimate and the limit.
    """
    nbytes = 8.0 * R * ((steps + 1) * nx * 2 + steps * (nx + nu))
    check_budget(f"`n_rollouts` = {R:,} x `steps` = {steps:,} (nx = {nx}, nu = {nu})", nbytes,
                 detail="states, noise and controls", memory=memory,
                 hint="fewer `n_rollouts` or `steps`")

def rollout(
    model: Model,
    x0: ArrayLike,
    controls: Controls,
    dt: float,
    *,
    steps: int | None = None,
    n_rollouts: int = 1,
    noise_std: ArrayLike | None = None,
    noise: ArrayLike | None = None,
    method: str = "euler",
    substeps: int = 1,
    seed: int | None = None,
    rng: RandomSource | None = None,
    disturbance: Any = None,
    disturbance_mode: str = "dynamics",
    disturbance_states: tuple[str, ...] | None = None,
    clip: bool = False,
    params: ArrayLike | Mapping[str, float] | None = None,
    vectorized: bool | None = None,
) -> Rollout:
    """Simulate `n_rollouts` trajectories of `model` over K steps of length `dt`.

    Each step is ``x_{k+1} = F(x_k, u_k, d_k) [+ dt * D_{k+1}] + w_k`` where ``F`` is the
    model's `method` step (with `substeps`), ``d_k`` the disturbance in ``"dynamics"`` mode,
    ``D_{k+1}`` the disturbance in ``"after_step"`` mode (added to `disturbance_states`,
    evaluated at the stepped state) and ``w_k`` the process noise.

    Parameters
    ----------
    model : Model
        The system to simulate.
    x0 : array_like, shape (nx,) or (n_rollouts, nx)
        Initial state, shared by all rollouts or one per rollout.
    controls : array_like, shape (K, nu) or (n_rollouts, K, nu); or callable
        Open-loop controls, or a feedback law ``controls(t, X) -> U`` with ``X`` of shape
        (n_rollouts, nx) and ``U`` of shape (n_rollouts, nu) or (nu,). With
        ``vectorized=False`` it is called once per rollout as ``controls(t, x)`` with
        ``x`` of shape (nx,), returning (nu,).
    dt : float
        Step length, > 0.
    steps : int, optional
        Number of steps K; required when `controls` is callable, and must match an array.
    n_rollouts : int, optional
        Number of trajectories R (>= 1).
    noise_std : array_like, shape (nx,) or scalar, optional
        Standard deviations of the additive zero-mean Gaussian state noise after each step.
    noise : array_like, shape (n_rollouts, K, nx), optional
        The additive state noise itself (instead of `noise_std`).
    method : {"euler", "rk4"}
        The integrator of each step.
    substeps : int, optional
        Integrator substeps per step.
    seed : int, optional
        Seed of a fresh ``numpy.random.default_rng`` for the noise.
    rng : numpy.random.Generator or numpy.random.RandomState, optional
        Source of the noise; a ``RandomState`` reproduces legacy ``np.random.seed`` scripts
        (draw order in the module docstring).
    disturbance : None, array_like, callable or object with ``as_disturbance(model)``
        See `ocpkit.dynamics.disturbance`.
    disturbance_mode : {"dynamics", "after_step"}
        Where the disturbance enters: the model's disturbance inputs during each step, or
        added to `disturbance_states` after it (see `ocpkit.dynamics.disturbance`).
    disturbance_states : sequence of str, optional
        States the disturbance is added to in ``"after_step"`` mode.
    clip : bool, optional
        Clip controls to the model's `control_bounds` before applying them.
    params : array_like, shape (np,), or mapping, optional
        Parameter values; the model's by default.
    vectorized : bool, optional
        Whether a callable `controls` takes all states at once; defaults to the callable's
        attribute ``vectorized`` if it has one, else True.

    Returns
    -------
    Rollout

    Examples
    --------
    >>> import numpy as np
    >>> from ocpkit.dynamics import Unicycle, rollout
    >>> K = 100
    >>> u = np.column_stack([np.ones(K), np.sin(np.linspace(0, 2 * np.pi, K))])
    >>> ro = rollout(Unicycle(), [0, 0, 0], u, 0.01, n_rollouts=10,
    ...              noise_std=[0.01, 0.01, 0.001], rng=np.random.RandomState(0))
    >>> ro.x.shape
    (10, 101, 3)
    """
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be an ocpkit Model, got {type(model).__name__}")
    R = check_int(n_rollouts, "n_rollouts", 1, MAX_STEPS)
    dt = check_positive(dt, "dt")
    if steps is not None:
        steps = check_int(steps, "steps", 1, MAX_STEPS)
        if R * steps > MAX_STEPS:
            raise ValueError(f"`n_rollouts` x `steps` must be <= {MAX_STEPS:,} states, got "
                             f"{R:,} x {steps:,} = {R * steps:,}")
        check_rollout_memory(R, steps, model.nx, model.nu)
    X0 = _initial(model, x0, R)
    if callable(controls):
        if steps is None:
            raise ValueError("`steps` is required when `controls` is callable")
        if vectorized is None:
            vectorized = bool(getattr(controls, "vectorized", True))
        reset = getattr(controls, "reset", None)
        if callable(reset):  # a stateful controller (the Controller protocol): a fresh run
            if R > 1:
                raise ValueError(
                    f"a stateful controller (one with reset(), such as MPC) follows one "
                    f"trajectory; `n_rollouts` must be 1 with it, got {R}")
            reset()
        policy = _closed_loop(controls, bool(vectorized), model.nu)
        table, K = None, steps
    else:
        if vectorized is not None:
            raise ValueError("`vectorized` only applies to a callable `controls`")
        table, K = _open_loop(model, controls, steps, R)
        policy = None
        if steps is None:  # the length came with the controls
            check_rollout_memory(R, K, model.nx, model.nu)
    p = _params(model, params)
    W = _noise(model, R, K, noise_std, noise, seed, rng)
    dist = step_disturbance(disturbance, model, K, disturbance_mode, disturbance_states)
    check_bool(clip, "clip")
    step = batch_function(model.step_function(method, substeps), [True, True, False, False, True])

    t = np.arange(K + 1, dtype=float) * dt
    # Internally point-minor, (step, entry, rollout): each step reads and writes contiguous
    # rows of length R, the layout the batch step function works in.
    xs = np.empty((K + 1, model.nx, R))
    us = np.empty((K, model.nu, R))
    xs[0] = X0.T
    # the open-loop controls (K, nu, R), or None when `policy` computes them
    table_t: Any = None if table is None else table.transpose(1, 2, 0)
    zero_d = np.zeros((model.nd, R))
    lo_c = hi_c = None
    if clip:
        lo, hi = model.control_bounds_arrays()
        lo_c, hi_c = lo[:, None], hi[:, None]
    X = xs[0]
    for k in range(K):
        U = table_t[k] if policy is None else policy(t[k], X.T).T
        if clip:
            U = np.clip(U, lo_c, hi_c)
        if dist is not None and dist.mode == "dynamics":
            D = dist(k, t[k], X.T.copy()).T
        else:
            D = zero_d
        X = step(X, U, dt, p, D)[0]
        if dist is not None and dist.mode == "after_step":
            X[dist.index] += dt * dist(k, t[k + 1], X.T.copy()).T
        if W is not None:
            X += W[:, k].T
        xs[k + 1] = X
        us[k] = U
    warn_nonfinite(xs, t, dt)
    x_out = xs.transpose(2, 0, 1)  # views: (R, K+1, nx) and (R, K, nu)
    u_out = us.transpose(2, 0, 1)
    for a in (t, x_out, u_out):
        a.setflags(write=False)
    return Rollout(t, x_out, u_out, model.state_names, model.control_names)
