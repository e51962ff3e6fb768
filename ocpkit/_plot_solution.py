"""`plot_solution`: the states and controls of any solved problem against time.

One axes per state, then one per control, sharing the time axis: the nodes as markers, the
transcription's own curve between them (the collocation polynomial, or the shooting
integrator run from each node), the bounds as dashed lines, the junctions of a
`TrajectorySolution`'s phases as vertical lines, and optionally an accurate re-simulation of
the plan's controls (CVODES) over it. Public as `ocpkit.plotting.plot_solution`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from ._plot_style import axis_label, legend_outside
from .errors import DimensionError

if TYPE_CHECKING:
    from .ocp.solution.resimulate import Resimulation

__all__ = ["plot_solution"]

#: Points per interval of the curve drawn between the nodes.
_FINE = 8


def _phases(sol: Any) -> list:
    """The `Solution` objects of `sol`: its phases, or itself."""
    return list(sol.phases) if hasattr(sol, "phases") else [sol]


def _names(plans: list, attr: str) -> list[str]:
    out: list[str] = []
    for p in plans:
        out += [n for n in getattr(p, attr) if n not in out]
    return out


def _model_bounds(plans: list) -> dict[str, tuple[float, float]]:
    found: dict[str, tuple[float, float]] = {}
    for p in plans:
        model = getattr(p, "model", None)
        for table in ("state_bounds", "control_bounds"):
            for name, pair in (getattr(model, table, None) or {}).items():
                found.setdefault(name, (float(pair[0]), float(pair[1])))
    return found


def _fine_times(p: Any) -> np.ndarray:
    t = np.asarray(p.t, dtype=float)
    s = np.linspace(0.0, 1.0, _FINE + 1)[:-1]
    fine = (t[:-1, None] + np.diff(t)[:, None] * s[None, :]).ravel()
    return np.append(fine, t[-1])


def plot_solution(sol: Any, *, resimulate: bool = False,
                  bounds: Mapping[str, tuple[float, float]] | None = None,
                  units: Mapping[str, str] | None = None,
                  title: str | None = None) -> Figure:
    """Draw a `Solution` or `TrajectorySolution`: one axes per state and per control.

    Parameters
    ----------
    sol : Solution or TrajectorySolution
        A plan of any model; a trajectory's phases are drawn one after the other, their
        junctions marked.
    resimulate : bool
        Overlay the plan's controls integrated accurately (CVODES, 10 points per interval);
        needs the model (``sol.model``).
    bounds : mapping of str to (float, float), optional
        Bounds to draw by state or control name (an infinite one is left out), on top of
        the model's own ``state_bounds`` and ``control_bounds``. Pass the OCP's with
        ``bounds=ocp.bounds()``.
    units : mapping of str to str, optional
        Units by name for the axis labels (``{"F": "N"}``), over ocpkit's `UNITS`.
    title : str, optional
        A title over the first axes (default: none).

    Returns
    -------
    matplotlib.figure.Figure
        ``nx + nu`` axes (the names of all phases together), time ``t [s]`` on the last.

    Raises
    ------
    DimensionError
        A bound named after no state or control, or a bound that is not a pair.
    """
    plans = _phases(sol)
    states, controls = _names(plans, "state_names"), _names(plans, "control_names")
    drawn = dict(_model_bounds(plans))
    for name, pair in (bounds or {}).items():
        if name not in states and name not in controls:
            raise DimensionError(f"`bounds` names {name!r}, which is no state or control "
                                 f"(states {states}, controls {controls})")
        if np.shape(pair) != (2,):
            raise DimensionError(f"`bounds[{name!r}]` must be (lower, upper), got {pair!r}")
        drawn[name] = (float(pair[0]), float(pair[1]))
    resims: list[Resimulation | None] = [None] * len(plans)
    if resimulate:
        from .ocp.solution.resimulate import resimulate as run

        resims = [run(p, "cvodes", 10) for p in plans]
    n = len(states) + len(controls)
    fig = Figure(figsize=(7.0, 1.8 * n + 0.7), layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]))
    for ax, name in zip(axes, states):
        _draw_state(ax, plans, resims, name)
    for ax, name in zip(axes[len(states):], controls):
        _draw_control(ax, plans, name)
    junctions = [float(p.t[0]) for p in plans[1:]]
    for ax, name in zip(axes, states + controls):
        for k, tj in enumerate(junctions):
            ax.axvline(tj, color="gray", lw=0.9, ls=":",
                       label="phase junction" if k == 0 else None)
        if name in drawn:
            lo, hi = drawn[name]
            finite = [b for b in (lo, hi) if np.isfinite(b)]
            for k, b in enumerate(finite):
                ax.axhline(b, color="tab:red", lw=0.9, ls="--",
                           label="bound" if k == 0 else None)
        ax.set_ylabel(axis_label(name, units))
        ax.grid(True, alpha=0.3)
        legend_outside(ax)
    axes[-1].set_xlabel("t [s]")
    if title:
        axes[0].set_title(title)
    return fig


def _draw_state(ax: Any, plans: list, resims: list, name: str) -> None:
    labels: set[str] = set()

    def once(label: str) -> str | None:
        if label in labels:
            return None
        labels.add(label)
        return label

    for p, res in zip(plans, resims):
        if name not in p.state_names:
            continue
        i = list(p.state_names).index(name)
        fine = _fine_times(p)
        between = ("collocation polynomial" if p.x_points is not None
                   else "integrator between nodes")
        ax.plot(fine, np.asarray(p.x_at(fine))[:, i], color="tab:blue", lw=1.3,
                label=once(between))
        ax.plot(p.t, p.x[:, i], "o", color="tab:blue", ms=3, label=once("nodes"))
        if res is not None:
            ax.plot(res.t, res.x[:, i], color="black", lw=1.0, ls="--",
                    label=once("re-simulation (cvodes)"))


def _draw_control(ax: Any, plans: list, name: str) -> None:
    labels: set[str] = set()
    for p in plans:
        if name not in p.control_names:
            continue
        j = list(p.control_names).index(name)
        polynomial = p.u_points is not None
        kind = ("control (collocation polynomial)" if polynomial
                else "control (piecewise constant)")
        label = None if kind in labels else kind
        labels.add(kind)
        if polynomial:
            fine = _fine_times(p)
            ax.plot(fine, np.asarray(p.u_at(fine))[:, j], color="tab:green", lw=1.3,
                    label=label)
        else:
            ax.step(p.t, np.append(p.u[:, j], p.u[-1, j]), where="post", color="tab:green",
                    lw=1.3, label=label)
