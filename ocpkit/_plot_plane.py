"""Figures in the plane: plans' paths among obstacles, planar-quadrotor paths over a wind field.

Package-private: the functions are public as `ocpkit.plotting.plot_plan_paths` and
`ocpkit.plotting.plot_quadrotor_paths` (see `ocpkit.plotting` for the conventions).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ._plot_style import finish_plane, plane_axes

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_plan_paths", "plot_quadrotor_paths"]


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
        Axes to draw into (default: a new figure).
    title : str, optional
        The axes' title.
    units : mapping of str to str, optional
        Units by state name, for the axis labels (see `UNITS`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.patches import Circle

    fig, ax = plane_axes(ax, (9.5, 5.5))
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
    finish_plane(ax, xy, title, units)
    return fig


# -- planar quadrotor (P3): obstacle, wind arrows, the vehicle drawn at intervals ----------
def _draw_planar_vehicle(ax: "Axes", px: float, py: float, phi: float, half: float, color: str,
                         label: str | None = None) -> None:
    """A bar of length 2 `half` along the body axis with short rotor posts along the thrust."""
    c, s = np.cos(phi), np.sin(phi)
    ends = np.array([[px - half * c, py - half * s], [px + half * c, py + half * s]])
    ax.plot(ends[:, 0], ends[:, 1], "-", color=color, lw=1.8, solid_capstyle="round",
            label=label)
    for e in ends:   # thrust acts along (-sin phi, cos phi)
        ax.plot([e[0], e[0] - 0.2 * half * s], [e[1], e[1] + 0.2 * half * c], "-", color=color,
                lw=1.2)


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
        The goal position, drawn as a marker.
    dashed : sequence of str, optional
        Labels drawn dashed (the nominal plan, say).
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
    from matplotlib.patches import Circle

    fig, ax = plane_axes(ax, (11.0, 5.0))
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
    finish_plane(ax, xy, title, units)
    return fig
