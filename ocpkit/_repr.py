"""Short one-line summaries of arrays, for the ``repr`` of result objects.

A result object (`Simulation`, `Rollout`, `Resimulation`) holds arrays of thousands of
numbers; its ``repr`` shows the sizes, the time span and the final state instead.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["short_vector", "short_names", "time_span"]


def short_vector(values: ArrayLike, digits: int = 4) -> str:
    """``[0.9774, 0.1166, -0.0043]``: a vector with `digits` significant digits.

    Parameters
    ----------
    values : array_like, shape (n,)
        The vector to summarise.
    digits : int
        Significant digits of each entry.
    """
    v = np.asarray(values, dtype=float).ravel()
    return "[" + ", ".join(f"{x:.{digits}g}" for x in v) + "]"


def short_names(names: Sequence[str]) -> str:
    """``(x, y, th)``: names without quotes."""
    return "(" + ", ".join(names) + ")"


def time_span(t: ArrayLike) -> str:
    """``t=[0, 8.535] s``: the first and last time of a grid, or ``t=[]`` when empty."""
    t = np.asarray(t, dtype=float).ravel()
    return "t=[]" if t.size == 0 else f"t=[{t[0]:.4g}, {t[-1]:.4g}] s"
