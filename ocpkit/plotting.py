"""Figures: rollout ensembles, paths in the plane and control histories.

Every function returns a `matplotlib.figure.Figure` (built without `pyplot`, so nothing
global is touched and nothing is shown); save it with ``fig.savefig(path)``. Functions that
accept ``ax`` draw into the given axes instead and return their figure.

Axes carry units: a state or control name in `UNITS` (the names of ocpkit's models) is
labelled ``"v [m/s]"``; ``units={"pos": "m"}`` adds or overrides entries. Every drawn
element has a legend entry, and legends sit outside the axes, where they hide no data.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ._plot_style import UNITS, axis_label, legend_outside
from ._validation import check_name
from .errors import DimensionError

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .dynamics.rollout import Rollout

__all__ = ["plot_rollouts", "plot_rollout_paths", "plot_controls", "plot_plan_paths", "plot_mesh",
           "UNITS"]

_THIN = dict(lw=0.7, alpha=0.55, color="tab:blue")
_BOLD = dict(lw=2.2, color="black")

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
    names : sequence of str, optional
        States to draw (default: all).
    nominal : Rollout or array_like, shape (K+1, nx), optional
        A reference trajectory (the noise-free rollout, say), drawn bold.
    ax : Axes or sequence of Axes, optional
        One axes per name to draw into.
    title : str, optional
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
    x, y : str, optional
        State names of the horizontal and vertical axes.
    nominal : Rollout or array_like, shape (K+1, nx), optional
        Drawn bold.
    ax : Axes, optional
    title : str, optional
    units : mapping of str to str, optional
        Units by state name, for the axis labels (see `UNITS`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    i = check_name(x, rollout.state_names, "state")
    j = check_name(y, rollout.state_names, "state")
    ref = _nominal_states(nominal, rollout)
    fig, ax = _plane_axes(ax, (7.0, 5.0))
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
    bounds : mapping of str to (float, float), optional
        Bounds drawn as dashed lines (a model's ``control_bounds``).
    ax : Axes or sequence of Axes, optional
    title : str, optional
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


def _plane_axes(ax: "Axes | None", figsize: tuple[float, float]) -> tuple[Figure, "Axes"]:
    """`ax` and its figure, or a new figure of `figsize` with one axes."""
    if ax is None:
        ax = Figure(figsize=figsize, layout="constrained").add_subplot()
    return ax.figure, ax


def _finish_plane(ax: "Axes", xy: tuple[str, str], title: str | None,
                  units: Mapping[str, str] | None = None) -> None:
    """Equal axes labelled by the state names `xy` with units, a light grid, the legend
    outside the axes and the title."""
    ax.set_aspect("equal")
    ax.set_xlabel(axis_label(xy[0], units))
    ax.set_ylabel(axis_label(xy[1], units))
    ax.grid(True, alpha=0.3)
    legend_outside(ax)
    if title:
        ax.set_title(title)


def plot_plan_paths(
    plans: Mapping[str, Any],
    *,
    xy: tuple[str, str] = ("x", "y"),
    heading: str | None = None,
    obstacles: Sequence[tuple[float, float, float]] = (),
    footprint: float | None = None,
    ax: "Axes | None" = None,
    title: str | None = None,
    units: Mapping[str, str] | None = None,
) -> Figure:
    """Paths of plans (solutions) in the plane, with obstacle disks and the robot's footprint.

    Parameters
    ----------
    plans : mapping of str to Solution
        Label -> plan (anything with ``state(name)``).
    xy : (str, str)
        The state names of the plane's axes.
    heading : str, optional
        A heading-angle state; arrows show it at every fifth node.
    obstacles : sequence of (cx, cy, radius)
        Disks drawn filled.
    footprint : float, optional
        Robot radius, drawn as circles at every fifth node.
    ax : Axes, optional
    title : str, optional
    units : mapping of str to str, optional
        Units by state name, for the axis labels (see `UNITS`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.patches import Circle

    fig, ax = _plane_axes(ax, (9.5, 5.5))
    for k, (cx, cy, r) in enumerate(obstacles):
        ax.add_patch(Circle((cx, cy), r, color="tab:red", alpha=0.35, lw=0,
                            label="obstacle" if k == 0 else None))
    colors = ["tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown"]
    for n, ((label, plan), color) in enumerate(zip(plans.items(), colors * 4)):
        px, py = plan.state(xy[0]), plan.state(xy[1])
        ax.plot(px, py, "-", color=color, lw=1.6, label=label)
        ax.plot(px, py, ".", color=color, ms=3, label="nodes" if n == 0 else None)
        idx = np.arange(0, len(px), 5)
        if footprint is not None:
            for i in idx:
                first = n == 0 and i == 0
                ax.add_patch(Circle((px[i], py[i]), footprint, fill=False, color=color, lw=0.6,
                                    label=f"robot footprint (r = {footprint:g} m), every 5th node"
                                    if first else None))
        if heading is not None:
            th = plan.state(heading)
            ax.quiver(px[idx], py[idx], np.cos(th[idx]), np.sin(th[idx]), color=color,
                      angles="xy", scale_units="xy", scale=3.0, width=0.004,
                      label=f"heading {heading} (arrows)" if n == 0 else None)
    _finish_plane(ax, xy, title, units)
    return fig


# -- planar quadrotor (P3): obstacle, wind arrows, the vehicle drawn at intervals ----------
def _draw_planar_vehicle(ax: "Axes", px: float, py: float, phi: float, l: float, color: str,
                         label: str | None = None) -> None:
    """A bar of length 2 l along the body axis with short rotor posts along the thrust."""
    c, s = np.cos(phi), np.sin(phi)
    ends = np.array([[px - l * c, py - l * s], [px + l * c, py + l * s]])
    ax.plot(ends[:, 0], ends[:, 1], "-", color=color, lw=1.8, solid_capstyle="round",
            label=label)
    for e in ends:   # thrust acts along (-sin phi, cos phi)
        ax.plot([e[0], e[0] - 0.2 * l * s], [e[1], e[1] + 0.2 * l * c], "-", color=color, lw=1.2)


def plot_quadrotor_paths(
    paths: Mapping[str, Any],
    *,
    xy: tuple[str, str] = ("x", "y"),
    angle: str = "phi",
    obstacle: tuple[float, float, float] | None = None,
    margin: float | None = None,
    wind: Any = None,
    half_length: float = 1.0,
    every: int = 10,
    goal: ArrayLike | None = None,
    dashed: Sequence[str] = (),
    ax: "Axes | None" = None,
    title: str | None = None,
    units: Mapping[str, str] | None = None,
) -> Figure:
    """Planar-quadrotor paths over the wind field, with the obstacle and the vehicle drawn.

    Parameters
    ----------
    paths : mapping of str to trajectory
        Label -> anything with ``state(name)`` (a `Solution`, a `Simulation`).
    xy : (str, str), optional
        Position states.
    angle : str, optional
        Pitch-angle state, for the vehicle outlines.
    obstacle : (cx, cy, radius), optional
        Drawn as a filled disk.
    margin : float, optional
        Planning clearance from the obstacle's centre, drawn as a dotted circle.
    wind : WindField, optional
        Arrows at its grid points (``xs``, ``ys``, ``wx``, ``wy`` of shape (nx, ny)); the
        longest is one grid cell long.
    half_length : float, optional
        Vehicle half-length ``l``.
    every : int, optional
        The vehicle is drawn at every `every`-th point and at the last.
    goal : array_like, shape (2,), optional
    dashed : sequence of str, optional
        Labels drawn dashed (the nominal plan, say).
    ax : Axes, optional
    title : str, optional
    units : mapping of str to str, optional
        Units by state name, for the axis labels (see `UNITS`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.patches import Circle

    fig, ax = _plane_axes(ax, (11.0, 5.0))
    if wind is not None:
        PX, PY = np.meshgrid(wind.xs, wind.ys, indexing="ij")
        wx, wy = np.asarray(wind.wx), np.asarray(wind.wy)
        cell = min(np.diff(wind.xs).min(), np.diff(wind.ys).min())
        k = cell / max(float(np.hypot(wx, wy).max()), 1e-12)
        ax.quiver(PX, PY, k * wx, k * wy, angles="xy", scale_units="xy", scale=1.0,
                  color="0.6", width=0.0025, label="wind (longest arrow: one grid cell)")
    if obstacle is not None:
        cx, cy, r = obstacle
        ax.add_patch(Circle((cx, cy), r, color="tab:red", alpha=0.35, lw=0, label="obstacle"))
        if margin is not None:
            ax.add_patch(Circle((cx, cy), margin, fill=False, ls=":", color="tab:red",
                                label=f"planning margin {margin:g} m"))
    colors = ["black", "tab:orange", "tab:blue", "tab:green", "tab:purple"]
    step = max(int(every), 1)
    for n, ((label, traj), color) in enumerate(zip(paths.items(), colors * 4)):
        px, py, phi = traj.state(xy[0]), traj.state(xy[1]), traj.state(angle)
        ax.plot(px, py, "--" if label in dashed else "-", color=color, lw=1.5, label=label)
        for i in sorted(set(range(0, len(px), step)) | {len(px) - 1}):
            first = n == 0 and i == 0
            _draw_planar_vehicle(ax, px[i], py[i], phi[i], half_length, color,
                                 f"vehicle (2 l = {2 * half_length:g} m), every {step} points"
                                 if first else None)
    if goal is not None:
        ax.plot(*np.asarray(goal, dtype=float)[:2], "*", ms=12, color="gold", mec="black",
                label="goal", zorder=5)
    _finish_plane(ax, xy, title, units)
    return fig


__all__ += ["plot_quadrotor_paths"]


def plot_mesh(
    solutions: Mapping[str, Any],
    state: str,
    *,
    exact: Any = None,
    xlims: Sequence[tuple[float, float]] | None = None,
    time_unit: str = "s",
    state_unit: str = "-",
    title: str | None = None,
) -> Figure:
    """Plans on their meshes: a state between the nodes, and the interval lengths.

    Top row: state `state` of each solution sampled on its own polynomial (`Solution.x_at`),
    nodes marked, next to `exact` if given; one column per window of `xlims` (default the
    whole horizon). Bottom row: the interval lengths ``t_{k+1} - t_k`` against time, on a
    logarithmic axis (a refined mesh is fine where the solution changes fast).

    Parameters
    ----------
    solutions : mapping of str to Solution
        Label -> plan (for instance "uniform, N = 100" and "refined, N = 97").
    state : str
        The state to draw.
    exact : callable, optional
        ``exact(t) -> (K,)``, the exact state for times ``t`` (K,), drawn dashed.
    xlims : sequence of (float, float), optional
        Time windows, one column each (a boundary layer at each end, say).
    time_unit, state_unit : str
        Units for the axis labels.
    title : str, optional
    """
    windows = list(xlims) if xlims else [None]
    fig = Figure(figsize=(4.2 * len(windows) + 1.0, 5.6), layout="constrained")
    axes = fig.subplots(2, len(windows), squeeze=False)
    colors = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange")
    for col, window in enumerate(windows):
        top, bottom = axes[0, col], axes[1, col]
        for (label, sol), color in zip(solutions.items(), colors):
            i = check_name(state, sol.state_names, "state")
            lo, hi = window if window is not None else (float(sol.t[0]), float(sol.t[-1]))
            lo, hi = max(lo, float(sol.t[0])), min(hi, float(sol.t[-1]))
            t = np.linspace(lo, hi, 800)
            inside = (sol.t >= lo) & (sol.t <= hi)
            top.plot(t, sol.x_at(t)[:, i], color=color, lw=1.4, label=f"{label}: {state}(t)")
            top.plot(sol.t[inside], sol.x[inside, i], "o", color=color, ms=3,
                     label=f"{label}: nodes")
            h = np.diff(sol.t)
            bottom.stairs(h, sol.t, color=color, lw=1.4, baseline=None,
                          label=f"{label}: interval length")
        if exact is not None:
            ref = next(iter(solutions.values()))
            lo, hi = window if window is not None else (float(ref.t[0]), float(ref.t[-1]))
            t = np.linspace(lo, hi, 800)
            top.plot(t, np.asarray(exact(t), dtype=float), "k--", lw=1.0, label=f"exact {state}(t)")
        if window is not None:
            top.set_xlim(*window)
            bottom.set_xlim(*window)
        bottom.set_yscale("log")
        top.set_ylabel(f"{state} [{state_unit}]")
        bottom.set_ylabel(f"interval length [{time_unit}]")
        bottom.set_xlabel(f"time [{time_unit}]")
        top.grid(alpha=0.3)
        bottom.grid(alpha=0.3, which="both")
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[1, 0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title)
    return fig
