"""Figures: rollout ensembles, paths in the plane and control histories.

Every function returns a `matplotlib.figure.Figure` (built without `pyplot`, so nothing
global is touched and nothing is shown); save it with ``fig.savefig(path)``. Functions that
accept ``ax`` draw into the given axes instead and return their figure.

Axes carry units: a state or control name in `UNITS` (the names of ocpkit's models) is
labelled ``"v [m/s]"``; ``units={"pos": "m"}`` adds or overrides entries. Every drawn
element has a legend entry, and legends sit outside the axes, where they hide no data.

The figures in the plane (`plot_plan_paths`, `plot_quadrotor_paths`), `plot_mesh` and
`plot_solution` (the states and controls of any solved problem) are defined in
package-private modules (`ocpkit._plot_plane`, `ocpkit._plot_mesh`, `ocpkit._plot_solution`)
and public here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ._plot_mesh import plot_mesh
from ._plot_optima import plot_optima
from ._plot_plane import plot_plan_paths, plot_quadrotor_paths
from ._plot_solution import plot_solution
from ._plot_style import UNITS, axis_label, legend_outside, plane_axes
from ._validation import check_name
from .errors import DimensionError

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .dynamics.rollout import Rollout

__all__ = ["plot_rollouts", "plot_rollout_paths", "plot_controls", "plot_plan_paths", "plot_mesh",
           "UNITS", "plot_quadrotor_paths", "plot_solution", "plot_optima"]

_THIN: Mapping[str, Any] = MappingProxyType(dict(lw=0.7, alpha=0.55, color="tab:blue"))
_BOLD: Mapping[str, Any] = MappingProxyType(dict(lw=2.2, color="black"))

def _axes_grid(n: int, ax: Any, width: float = 6.0, height: float = 2.0) -> tuple[Figure, list]:
    if ax is None:
        fig = Figure(figsize=(width, height * n + 0.6), layout="constrained")
        axes = list(np.atleast_1d(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]))
        return fig, axes
    axes = list(np.atleast_1d(ax).ravel())
    if len(axes) != n:
        raise DimensionError(f"`ax` must hold {n} axes (one per name), got {len(axes)}")
    return axes[0].figure, axes


def _nominal_states(nominal: Any, ro: "Rollout") -> np.ndarray | None:
    if nominal is None:
        return None
    arr = np.asarray(getattr(nominal, "x", nominal), dtype=float)
    if arr.ndim == 3:
        arr = arr[0]
    if arr.shape != ro.x.shape[1:]:
        raise DimensionError(
            f"`nominal` must have shape (K+1, nx) = {ro.x.shape[1:]}, got {arr.shape}"
        )
    return arr


def plot_rollouts(
    rollout: "Rollout",
    names: Sequence[str] | None = None,
    nominal: "Rollout | ArrayLike | None" = None,
    ax: "Axes | Sequence[Axes] | None" = None,
    *,
    title: str | None = None,
    units: Mapping[str, str] | None = None,
) -> Figure:
    """States of every rollout over time, one panel per state.

    Parameters
    ----------
    rollout : Rollout
        The ensemble to draw.
    names : sequence of str, optional
        States to draw (default: all).
    nominal : Rollout or array_like, shape (K+1, nx), optional
        A reference trajectory (the noise-free rollout, say), drawn bold.
    ax : Axes or sequence of Axes, optional
        One axes per name to draw into.
    title : str, optional
        The figure's title.
    units : mapping of str to str, optional
        Units by state name, for the axis labels (see `UNITS`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(rollout.state_names if names is None else names)
    idx = [check_name(n, rollout.state_names, "state") for n in names]
    ref = _nominal_states(nominal, rollout)
    fig, axes = _axes_grid(len(names), ax, width=7.0)
    for a, i, name in zip(axes, idx, names):
        lines = a.plot(rollout.t, rollout.x[:, :, i].T, **_THIN)
        lines[0].set_label(f"rollouts ({rollout.n_rollouts})")
        if ref is not None:
            a.plot(rollout.t, ref[:, i], label="noise-free", **_BOLD)
        a.set_ylabel(axis_label(name, units))
        a.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    legend_outside(axes[0])
    if title:
        fig.suptitle(title)
    return fig


def plot_rollout_paths(
    rollout: "Rollout",
    x: str = "x",
    y: str = "y",
    nominal: "Rollout | ArrayLike | None" = None,
    ax: "Axes | None" = None,
    *,
    title: str | None = None,
    units: Mapping[str, str] | None = None,
) -> Figure:
    """Paths of every rollout in the plane of states `x` and `y`.

    Parameters
    ----------
    rollout : Rollout
        The ensemble to draw.
    x, y : str, optional
        State names of the horizontal and vertical axes.
    nominal : Rollout or array_like, shape (K+1, nx), optional
        Drawn bold.
    ax : Axes, optional
        Axes to draw into (default: a new figure).
    title : str, optional
        The axes' title.
    units : mapping of str to str, optional
        Units by state name, for the axis labels (see `UNITS`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    i = check_name(x, rollout.state_names, "state")
    j = check_name(y, rollout.state_names, "state")
    ref = _nominal_states(nominal, rollout)
    fig, ax = plane_axes(ax, (7.0, 5.0))
    lines = ax.plot(rollout.x[:, :, i].T, rollout.x[:, :, j].T, **_THIN)
    lines[0].set_label(f"rollouts ({rollout.n_rollouts})")
    ax.plot(rollout.x[:, -1, i], rollout.x[:, -1, j], "o", ms=3, color="tab:blue",
            label="final states")
    if ref is not None:
        ax.plot(ref[:, i], ref[:, j], label="noise-free", **_BOLD)
    legend_outside(ax)
    ax.set_xlabel(axis_label(x, units))
    ax.set_ylabel(axis_label(y, units))
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)
    return fig


def plot_controls(
    t: ArrayLike,
    u: ArrayLike,
    names: Sequence[str],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    ax: "Axes | Sequence[Axes] | None" = None,
    *,
    title: str | None = None,
    units: Mapping[str, str] | None = None,
    label: str = "control",
    bound_label: str = "bound",
) -> Figure:
    """Piecewise-constant controls, one panel per control, with optional bounds.

    Parameters
    ----------
    t : array_like, shape (K+1,) or (K,)
        Step boundaries (or step start times; the last step is then as long as the one
        before it).
    u : array_like, shape (K, nu)
        Control values over each step.
    names : sequence of str, length nu
        The controls' names, for the labels.
    bounds : mapping of str to (float, float), optional
        Bounds drawn as dashed lines (a model's ``control_bounds``).
    ax : Axes or sequence of Axes, optional
        One axes per control to draw into (default: a new figure).
    title : str, optional
        The figure's title.
    units : mapping of str to str, optional
        Units by control name, for the axis labels (see `UNITS`).
    label, bound_label : str, optional
        Legend entries of the controls and of the bound lines (``"bound (not applied)"``
        for controls that were not clipped, say).

    Returns
    -------
    matplotlib.figure.Figure
    """
    u = np.asarray(u, dtype=float)
    names = list(names)
    if u.ndim == 1 and len(names) == 1:
        u = u[:, None]
    if u.ndim != 2 or u.shape[1] != len(names):
        raise DimensionError(
            f"`u` must have shape (K, {len(names)}) for names {names}, got {u.shape}"
        )
    t = np.asarray(t, dtype=float).ravel()
    K = u.shape[0]
    if t.shape == (K,) and K >= 2:
        t = np.append(t, 2 * t[-1] - t[-2])
    if t.shape != (K + 1,):
        raise DimensionError(f"`t` must have shape ({K + 1},) or ({K},), got {t.shape}")
    fig, axes = _axes_grid(len(names), ax, width=7.0)
    for a, c, name in zip(axes, range(len(names)), names):
        a.stairs(u[:, c], t, lw=1.6, color="tab:orange", baseline=None, label=label)
        lo, hi = (bounds or {}).get(name, (None, None))
        drawn = [b for b in (lo, hi) if b is not None and np.isfinite(b)]
        for k, b in enumerate(drawn):
            a.axhline(b, ls="--", lw=1.0, color="gray", label=bound_label if k == 0 else None)
        a.set_ylabel(axis_label(name, units))
        a.grid(True, alpha=0.3)
        legend_outside(a)
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return fig
