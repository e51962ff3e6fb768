"""`simulate`: one closed-loop (or open-loop) run of a model under a controller.

A thin layer over `ocpkit.dynamics.rollout` with one rollout: the integration, clipping,
noise and disturbance handling live there, so a simulated run and an ensemble of rollouts
step the model the same way.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import MAX_STEPS, check_int, check_name
from ..dynamics.model import Model
from ..dynamics.rollout import rollout
from ..errors import DimensionError
from .base import check_model

__all__ = ["Simulation", "simulate"]


@dataclass(frozen=True)
class Simulation:
    """One simulated trajectory.

    Attributes
    ----------
    t : ndarray, shape (steps+1,)
        Times ``k * dt``.
    x : ndarray, shape (steps+1, nx)
        States; ``x[0]`` is the initial state.
    u : ndarray, shape (steps, nu)
        Controls applied over each step (after clipping).
    state_names, control_names : tuple of str
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    u: NDArray[np.float64]
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]

    @property
    def final(self) -> NDArray[np.float64]:
        """The final state, shape (nx,)."""
        return self.x[-1]

    def state(self, name: str) -> NDArray[np.float64]:
        """State `name` over time, shape (steps+1,)."""
        return self.x[:, check_name(name, self.state_names, "state")]

    def control(self, name: str) -> NDArray[np.float64]:
        """Control `name` over the steps, shape (steps,)."""
        return self.u[:, check_name(name, self.control_names, "control")]

    def distance_to(
        self, point: ArrayLike, states: tuple[str, str] = ("x", "y")
    ) -> NDArray[np.float64]:
        """Euclidean distance of `states` to `point` at every step, shape (steps+1,)."""
        idx = [check_name(s, self.state_names, "state") for s in states]
        return np.linalg.norm(self.x[:, idx] - np.asarray(point, dtype=float), axis=1)

    def __repr__(self) -> str:
        from .._repr import short_names, short_vector, time_span

        return (f"Simulation(steps={self.u.shape[0]}, {time_span(self.t)}, "
                f"states={short_names(self.state_names)}, final={short_vector(self.final)})")


def simulate(
    model: Model,
    controller: Any,
    x0: ArrayLike,
    dt: float,
    steps: int,
    *,
    disturbance: Any = None,
    disturbance_mode: str = "dynamics",
    disturbance_states: tuple[str, ...] | None = None,
    method: str = "euler",
    substeps: int = 1,
    clip: bool = True,
    noise_std: ArrayLike | None = None,
    seed: int | None = None,
    rng: np.random.Generator | np.random.RandomState | None = None,
    params: ArrayLike | Mapping[str, float] | None = None,
) -> Simulation:
    """Simulate `model` from `x0` for `steps` steps of `dt` under `controller`.

    Step ``k`` applies ``u_k = controller(t_k, x_k)`` (clipped to the model's control bounds
    when `clip`), advances the model by one `method` step, then adds the disturbance and the
    noise as `rollout` does.

    Parameters
    ----------
    model : Model
        The plant.
    controller : Controller, or array_like of shape (steps, nu)
        A feedback law ``u = controller(t, x)`` called with ``x`` of shape (nx,) (or with
        (1, nx) if it has a true attribute ``vectorized``); an array is applied open loop.
        A stateful controller (one with ``reset()``, such as `MPC`) is reset first.
    x0 : array_like, shape (nx,)
        Initial state.
    dt : float
        Step length, > 0.
    steps : int
        Number of steps, >= 1.
    disturbance : None, array_like, callable or object with ``as_disturbance(model)``
        A `WindField`, say; see `ocpkit.dynamics.disturbance`.
    disturbance_mode : {"dynamics", "after_step"}
        ``"dynamics"`` (default) feeds the disturbance into the model's disturbance inputs
        during each step; ``"after_step"`` adds ``dt * d(x_{k+1})`` to `disturbance_states`
        after each step, evaluated at the new state: the homework's
        ``v += dt * wind(x, y)`` after each Euler step.
    disturbance_states : sequence of str, optional
        States of ``"after_step"`` mode (a `WindField` names its velocity states itself).
    method : {"euler", "rk4"}
        The integrator of each step.
    substeps : int, optional
        Integrator substeps per step.
    clip : bool, optional
        Clip controls to the model's control bounds (default True).
    noise_std : array_like, shape (nx,) or scalar, optional
        Standard deviations of additive Gaussian state noise after each step.
    seed : int, optional
        Seed of the noise (``numpy.random.default_rng(seed)``).
    rng : numpy.random.Generator or numpy.random.RandomState, optional
        Source of the noise instead of `seed`.
    params : array_like, shape (np,), or mapping, optional
        Model parameters of the simulated plant (the controller may assume others).

    Returns
    -------
    Simulation
        ``t`` (steps+1,), ``x`` (steps+1, nx), ``u`` (steps, nu).

    Examples
    --------
    >>> import numpy as np
    >>> from ocpkit.controllers import LQR, simulate
    >>> from ocpkit.dynamics import DoubleIntegrator
    >>> di = DoubleIntegrator()
    >>> lqr = LQR(di, np.zeros(4), np.zeros(2), np.eye(4), np.eye(2))
    >>> sim = simulate(di, lqr, [0.5, 0.0, 0.0, 0.0], 0.01, 1000)
    >>> bool(np.abs(sim.final).max() < 1e-2)
    True
    """
    check_model(model)
    steps = check_int(steps, "steps", 1, MAX_STEPS)
    try:
        x0 = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(
            f"`x0` must be a numeric state of shape ({model.nx},), got {x0!r}") from None
    if x0.ndim != 1:
        raise DimensionError(
            f"`x0` must have shape ({model.nx},) (one trajectory), got shape {x0.shape}"
        )
    if callable(controller):
        controls = controller
        vectorized = bool(getattr(controller, "vectorized", False))
    elif controller is None:
        raise TypeError("`controller` must be a callable (t, x) -> u or an array (steps, nu)")
    else:
        if isinstance(controller, (str, bytes)):
            raise TypeError(
                "`controller` must be a callable (t, x) -> u or an array (steps, nu), "
                f"got {controller!r}"
            )
        controls, vectorized = controller, None
    try:
        ro = _rollout(model, x0, controls, dt, steps, method, substeps, noise_std, seed, rng,
                      disturbance, disturbance_mode, disturbance_states, clip, params, vectorized)
    except DimensionError as exc:  # rollout's words for what simulate calls `controller`
        msg = str(exc)
        if not msg.startswith("`controls"):
            raise
        raise DimensionError(msg.replace("`controls(t, X)`", "`controller(t, x)`")
                             .replace("`controls`", "`controller`")) from None
    return Simulation(ro.t, ro.x[0], ro.u[0], ro.state_names, ro.control_names)


def _rollout(model, x0, controls, dt, steps, method, substeps, noise_std, seed, rng,
             disturbance, disturbance_mode, disturbance_states, clip, params, vectorized):
    return rollout(
        model,
        x0,
        controls,
        dt,
        steps=steps,
        method=method,
        substeps=substeps,
        noise_std=noise_std,
        seed=seed,
        rng=rng,
        disturbance=disturbance,
        disturbance_mode=disturbance_mode,
        disturbance_states=disturbance_states,
        clip=clip,
        params=params,
        vectorized=vectorized,
    )
