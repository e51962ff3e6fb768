"""Labels and legends shared by ocpkit's figures: units of the models' names, legends
placed outside the data area."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["UNITS", "axis_label", "legend_outside"]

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
