"""The mesh figure: plans on their meshes, a state between the nodes and the interval lengths.

Package-private: the function is public as `ocpkit.plotting.plot_mesh`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._validation import check_name

__all__ = ["plot_mesh"]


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
        The figure's title.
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
