"""Shifting a plan forward in time: the warm start of a re-plan one sampling step later.

Every variable and constraint row of an ocpkit NLP has a family and a position in the
horizon (`ocpkit.ocp.nlp.duals.DualLayout`). Shifting by a fraction ``s`` of the horizon gives
each entry the old value of its own family at ``tau + s``: an exact index shift when ``s``
is a whole number of intervals, linear interpolation otherwise; past the end of the
horizon the last value is held (the tail extrapolated by a constant). Families with a
single entry (initial and final state rows, a final time shared by the horizon) keep their
value. The same map serves primal values and multipliers (on one mesh, bound multipliers
keep their step-length scale).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ShiftMap", "Shifter", "shift_map"]


@dataclass(frozen=True)
class ShiftMap:
    """``new = (1 - a) * old[i0] + a * old[i1]``, entry by entry.

    Attributes
    ----------
    i0, i1 : ndarray of int, shape (n,)
    a : ndarray, shape (n,)
    """

    i0: NDArray[np.int64]
    i1: NDArray[np.int64]
    a: NDArray[np.float64]

    def __call__(self, old: NDArray[np.float64]) -> NDArray[np.float64]:
        """Apply the shift to `old`, shape (n,)."""
        return old[self.i0] + self.a * (old[self.i1] - old[self.i0])


def _groups(families: NDArray[np.str_], taus: NDArray[np.float64]) -> list[NDArray[np.int64]]:
    """Indices of each family, sorted by position."""
    out = []
    for fam in np.unique(families):
        idx = np.flatnonzero(families == fam)
        out.append(idx[np.argsort(taus[idx], kind="stable")])
    return out


def shift_map(families: NDArray[np.str_], taus: NDArray[np.float64], s: float,
              groups: list[NDArray[np.int64]] | None = None) -> ShiftMap:
    """The map that shifts values laid out as ``(families, taus)`` by `s` of the horizon.

    Parameters
    ----------
    families : ndarray of str, shape (n,)
        The family of each value (a state or a control, say): values move within their family.
    taus : ndarray, shape (n,)
        Positions in the horizon, in [0, 1].
    s : float
        The shift as a fraction of the horizon, >= 0.
    groups : list of ndarray, optional
        ``_groups(families, taus)``, when already computed.

    Returns
    -------
    ShiftMap
    """
    n = families.size
    i0 = np.arange(n)
    i1 = np.arange(n)
    a = np.zeros(n)
    for idx in groups if groups is not None else _groups(families, taus):
        if idx.size == 1:
            continue
        t = taus[idx]
        target = np.clip(t + s, t[0], t[-1])
        # Entries at one position (collocation states of one interval share none; a
        # final time carried per node has one per node): the right neighbour's value.
        j = np.clip(np.searchsorted(t, target, side="right") - 1, 0, idx.size - 1)
        k = np.minimum(j + 1, idx.size - 1)
        span = t[k] - t[j]
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(span > 0, (target - t[j]) / np.where(span > 0, span, 1.0), 0.0)
        # A target within round-off of a node takes that node exactly.
        snap = np.isclose(w, 1.0, rtol=0, atol=1e-9)
        j = np.where(snap, k, j)
        w = np.where(snap | np.isclose(w, 0.0, rtol=0, atol=1e-9), 0.0, w)
        i0[idx] = idx[j]
        i1[idx] = idx[k]
        a[idx] = w
    return ShiftMap(i0, i1, a)


class Shifter:
    """Shift maps of one NLP's variables and rows, cached by shift.

    Parameters
    ----------
    layout : ocpkit.ocp.nlp.duals.DualLayout
    """

    def __init__(self, layout) -> None:
        self.layout = layout
        self._col_groups = _groups(layout.col_family, layout.col_tau)
        self._row_groups = _groups(layout.row_family, layout.row_tau)
        self._cache: dict[float, tuple[ShiftMap, ShiftMap]] = {}

    def maps(self, s: float) -> tuple[ShiftMap, ShiftMap]:
        """``(variables, rows)`` shift maps for a shift `s` (fraction of the horizon)."""
        key = round(float(s), 12)
        out = self._cache.get(key)
        if out is None:
            lay = self.layout
            out = (shift_map(lay.col_family, lay.col_tau, key, self._col_groups),
                   shift_map(lay.row_family, lay.row_tau, key, self._row_groups))
            if len(self._cache) < 64:  # free-time horizons shift by ever new amounts
                self._cache[key] = out
        return out
