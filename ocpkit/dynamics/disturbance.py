"""The disturbance protocol of `rollout`: what may be passed as ``disturbance=`` and how
it becomes one function ``(k, t, X) -> D`` evaluated once per step for all rollouts.

Accepted forms (``nd`` is the number of disturbance entries: the model's disturbance
inputs in ``"dynamics"`` mode, the number of ``disturbance_states`` in ``"after_step"``):

1. ``None``: no disturbance.
2. An array of shape (nd,): constant.
3. An array of shape (K, nd): one value per step.
4. A callable ``(t, X) -> D`` with ``X`` of shape (R, nx) and ``D`` of shape (R, nd) or
   (nd,). It may carry an attribute ``states`` (a tuple of state names) that gives the
   default ``disturbance_states`` in ``"after_step"`` mode.
5. An object with a method ``as_disturbance(model)`` returning a callable as in 4
   (`WindField` is one).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._validation import check_name
from ..errors import DimensionError, OCPDefinitionError

if TYPE_CHECKING:
    from .model import Model

__all__ = ["DISTURBANCE_MODES", "StepDisturbance", "step_disturbance"]

DISTURBANCE_MODES = ("dynamics", "after_step")


class StepDisturbance:
    """A disturbance resolved for one rollout: ``self(k, t, X)`` gives (R, nd) values.

    Attributes
    ----------
    mode : {"dynamics", "after_step"}
    index : ndarray of int, shape (nd,)
        In ``"after_step"`` mode, the indices of the states the disturbance is added to
        (times ``dt``); empty in ``"dynamics"`` mode.
    nd : int
    """

    def __init__(
        self,
        fun: Callable[[int, float, NDArray[np.float64]], Any],
        nd: int,
        mode: str,
        index: Sequence[int] = (),
        label: str = "disturbance",
    ) -> None:
        self._fun = fun
        self.nd = nd
        self.mode = mode
        self.index = np.asarray(index, dtype=int)
        self._label = label

    def __call__(self, k: int, t: float, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """The disturbance of step `k` at time `t` for the states `X` (R, nx), shape (R, nd)."""
        R = X.shape[0]
        D = np.asarray(self._fun(k, t, X), dtype=float)
        if D.shape == (self.nd,):
            D = np.broadcast_to(D, (R, self.nd))
        elif D.shape != (R, self.nd):
            raise DimensionError(
                f"`{self._label}` must give shape ({R}, {self.nd}) or ({self.nd},) for "
                f"{R} states, got shape {D.shape}"
            )
        if not np.all(np.isfinite(D)):
            raise DimensionError(f"`{self._label}` returned non-finite values at t={t:g}")
        return D


def step_disturbance(
    disturbance: Any,
    model: "Model",
    steps: int,
    mode: str = "dynamics",
    states: Sequence[str] | None = None,
) -> StepDisturbance | None:
    """Resolve a ``disturbance=`` argument of `rollout` (see the module docstring).

    Parameters
    ----------
    disturbance : None, array_like, callable or object with ``as_disturbance``
        The ``disturbance=`` argument as the user gave it.
    model : Model
        The model that is stepped.
    steps : int
        Number of steps K, to check per-step arrays.
    mode : {"dynamics", "after_step"}
        ``"dynamics"`` feeds the values into the model's disturbance inputs during each
        step (held constant over the step, evaluated at its start ``(t_k, x_k)``);
        ``"after_step"`` adds ``dt * D`` to the states `states` after each step, evaluated
        at the stepped state and time ``(t_{k+1}, x_{k+1})`` (the homework's wind).
    states : sequence of str, optional
        The states of ``"after_step"`` mode; defaults to the callable's ``states``.

    Returns
    -------
    StepDisturbance or None
    """
    if mode not in DISTURBANCE_MODES:
        raise OCPDefinitionError(
            f"`disturbance_mode` must be one of {', '.join(map(repr, DISTURBANCE_MODES))}, "
            f"got {mode!r}"
        )
    if states is not None and mode != "after_step":
        raise OCPDefinitionError(
            "`disturbance_states` is only used with disturbance_mode='after_step'"
        )
    if disturbance is None:
        return None
    if hasattr(disturbance, "as_disturbance"):
        disturbance = disturbance.as_disturbance(model)
        if not callable(disturbance):
            raise TypeError("`disturbance.as_disturbance(model)` must return a callable")
    index: list[int] = []
    if mode == "after_step":
        if states is None:
            states = getattr(disturbance, "states", None)
        if states is None:
            raise OCPDefinitionError(
                "disturbance_mode='after_step' needs `disturbance_states` (the state names "
                "the disturbance is added to)"
            )
        if isinstance(states, str):
            raise OCPDefinitionError(
                f"`disturbance_states` must be a list of names, got the string {states!r}"
            )
        index = [check_name(s, model.state_names, "state") for s in states]
        nd = len(index)
    else:
        nd = model.nd
        if nd == 0:
            raise OCPDefinitionError(
                f"`disturbance` given, but model {model.name!r} has no disturbance inputs; "
                "use disturbance_mode='after_step' with `disturbance_states`"
            )
    if callable(disturbance):
        fun = disturbance
        return StepDisturbance(lambda k, t, X: fun(t, X), nd, mode, index)
    try:
        arr = np.asarray(disturbance, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            "`disturbance` must be None, an array, a callable (t, X) -> D or an object "
            f"with `as_disturbance(model)`, got {type(disturbance).__name__}"
        ) from None
    if arr.shape == (nd,):
        const = arr.copy()
        fun_k = lambda k, t, X: const  # noqa: E731
    elif arr.shape == (steps, nd):
        table = arr.copy()
        fun_k = lambda k, t, X: table[k]  # noqa: E731
    else:
        raise DimensionError(
            f"`disturbance` must have shape ({nd},) or ({steps}, {nd}), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError("`disturbance` must be finite")
    return StepDisturbance(fun_k, nd, mode, index)
