"""The distinct local optima of a multi-start search, overlaid: paths in a plane, or every
state over time, each optimum labelled with its cost and how many starts reached it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

from ._plot_style import axis_label, finish_plane, legend_outside, plane_axes
from ._validation import check_int, check_name

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["plot_optima"]


def _label(k: int, optimum: Any) -> str:
    starts = "start" if optimum.count == 1 else "starts"
    return (f"optimum {k}: J = {optimum.cost:.6f}, tf = {optimum.tf:.4f} s "
            f"({optimum.count} {starts})")


def plot_optima(
    result: Any,
    *,
    xy: tuple[str, str] | None = None,
    obstacles: Sequence[tuple[float, float, float]] = (),
    max_optima: int = 10,
    ax: Axes | None = None,
    title: str | None = None,
    units: Mapping[str, str] | None = None,
) -> Figure:
    """The distinct optima of a `multistart` result, overlaid and labelled.

    Parameters
    ----------
    result : MultiStart
        The search (`ocpkit.ocp.multistart`); its distinct optima are drawn, the lowest
        cost first.
    xy : (str, str), optional
        Two state names: draw the paths in that plane. Default: ``("x", "y")`` where the
        model has both, else every state over time (one panel per state).
    obstacles : sequence of (cx, cy, radius)
        Disks drawn in the plane (paths only).
    max_optima : int, optional
        Draw at most this many, the lowest costs first (default 10).
    ax : Axes, optional
        For paths: the axes to draw on.
    title : str, optional
        The figure's title (default: how many distinct optima of how many starts).
    units : mapping of str to str, optional
        Units by state name for the axis labels (ocpkit's models' names have theirs).

    Returns
    -------
    matplotlib.figure.Figure
    """
    max_optima = check_int(max_optima, "max_optima")
    optima = list(result.optima)[:max_optima]
    if not optima:
        raise ValueError("`result` has no converged start: there is no optimum to plot")
    names = tuple(optima[0].solution.state_names)
    if xy is None and {"x", "y"} <= set(names):
        xy = ("x", "y")
    colors = [f"C{k % 10}" for k in range(len(optima))]
    heading = title or f"{len(result.optima)} distinct optima of {result.n} starts"
    if xy is not None:
        for name in xy:
            check_name(name, names, "state")
        from matplotlib.patches import Circle

        fig, ax = plane_axes(ax, (11.5, 5.5))
        for k, (cx, cy, r) in enumerate(obstacles):
            ax.add_patch(Circle((cx, cy), r, color="tab:red", alpha=0.3, lw=0,
                                label="obstacle" if k == 0 else None))
        for k, (o, color) in enumerate(zip(optima, colors)):
            px, py = o.solution.state(xy[0]), o.solution.state(xy[1])
            ax.plot(px, py, "-", color=color, lw=2.0 if k == 0 else 1.2, label=_label(k, o))
        finish_plane(ax, xy, heading, units)
        return fig
    fig = Figure(figsize=(11.5, 1.8 * len(names) + 0.8), layout="constrained")
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for i, name in enumerate(names):
        for k, (o, color) in enumerate(zip(optima, colors)):
            axes[i].plot(o.solution.t, o.solution.x[:, i], "-", color=color,
                         lw=2.0 if k == 0 else 1.2, label=_label(k, o) if i == 0 else None)
        axes[i].set_ylabel(axis_label(name, units))
        axes[i].grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    legend_outside(axes[0])
    axes[0].set_title(heading)
    return fig

