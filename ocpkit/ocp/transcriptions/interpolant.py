"""`Interpolant`: how a transcription's states are sampled between the nodes.

A transcription returns one from `Transcription.interpolant`; `Solution.x_at` follows it.
Inside interval ``k`` (``t_k <= t < t_{k+1}``, normalized time ``s = (t - t_k) / h_k``):

- a polynomial: the states are the Lagrange polynomial through the node state ``x_k``
  (``s = 0``) and the values at ``roots[1:]`` that the NLP holds as variables (their
  positions in the NLP's variable vector: `columns`);
- a step function: the states are ``Phi(x_k, u_k, t - t_k, t_k, p, v)[0]``, the
  transcription's own integrator run over the part of the interval;
- neither: straight lines between the nodes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Interpolant"]


@dataclass(frozen=True, eq=False)
class Interpolant:
    """How `Solution.x_at` samples the states of a transcription between its nodes.

    Attributes
    ----------
    roots : ndarray, shape (d+1,), optional
        A polynomial: 0, then the normalized times in ``(0, 1]`` of the points it passes.
    columns : ndarray of int, shape (N, d, nx), optional
        With `roots`: where the values at ``roots[1:]`` sit in the NLP's variables.
    step : callable, optional
        A step function: ``step(spec)`` returns the ``casadi.Function``
        ``Phi(x, u, h, t0, p, v) -> (x_next, q)`` for the `ProblemSpec` `spec` (or None
        where it has none, e.g. a DAE: then straight lines).
    """

    roots: NDArray[np.float64] | None = None
    columns: NDArray[np.int_] | None = None
    step: Callable[[Any], Any] | None = None

    @property
    def kind(self) -> str:
        """``"polynomial"``, ``"step"`` or ``"lines"``."""
        if self.columns is not None:
            return "polynomial"
        return "step" if self.step is not None else "lines"
