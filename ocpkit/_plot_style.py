"""Labels, legends and plane axes shared by ocpkit's figures: units of the models' names,
legends placed outside the data area, equal axes for paths in the plane.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, cast

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["UNITS", "axis_label", "finish_plane", "legend_outside", "plane_axes"]

#: Units of the state and control names of ocpkit's models, for axis labels.
UNITS: Mapping[str, str] = MappingProxyType({
    "x": "m", "y": "m", "pos": "m", "vx": "m/s", "vy": "m/s", "vel": "m/s", "v": "m/s",
    "th": "rad", "phi": "rad", "om": "rad/s", "ax": "m/s²", "ay": "m/s²",
    "T1": "N", "T2": "N", "force": "N",
})


def axis_label(name: str, units: Mapping[str, str] | None) -> str:
    """``"v [m/s]"``: `name` with its unit from `units`, else from `UNITS`, else bare."""
    unit = (units or {}).get(name, UNITS.get(name))
    return f"{name} [{unit}]" if unit else name


def legend_outside(ax: "Axes", fontsize: float | str = 8) -> None:
    """The legend of `ax` to the right of it, outside the data area."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
              fontsize=fontsize)


def plane_axes(ax: "Axes | None", figsize: tuple[float, float]) -> tuple[Figure, "Axes"]:
    """`ax` and its figure, or a new figure of `figsize` with one axes."""
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=figsize, layout="constrained").add_subplot()
    # (an axes of a SubFigure gives that SubFigure, which is drawn and saved the same way)
    return cast("Figure", ax.figure), ax


def finish_plane(ax: "Axes", xy: tuple[str, str], title: str | None,
                 units: Mapping[str, str] | None = None) -> None:
    """Equal axes labelled by the state names `xy` with units, a light grid, the legend
    outside the axes and the title.
    """
    ax.set_aspect("equal")
    ax.set_xlabel(axis_label(xy[0], units))
    ax.set_ylabel(axis_label(xy[1], units))
    ax.grid(True, alpha=0.3)
    legend_outside(ax)
    if title:
        ax.set_title(title)
