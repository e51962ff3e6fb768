"""Figures of a `TrajectorySolution`: states and controls over physical time, with the phase
boundaries marked.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from matplotlib.figure import Figure

from ._plot_style import axis_label, legend_outside
from .errors import OCPDefinitionError

__all__ = ["plot_trajectory"]


def plot_trajectory(tsol: Any, states: Sequence[str] | None = None,
                    phase_names: Sequence[str] | None = None,
                    units: Mapping[str, str] | None = None, title: str | None = None) -> Figure:
    """One panel per state and one per control name, all phases over physical time.

    Parameters
    ----------
    tsol : TrajectorySolution
        The solution to draw.
    states : sequence of str, optional
        States to draw (default: the states every phase has).
    phase_names : sequence of str, optional
        Legend names of the phases (default "phase 0", "phase 1", ...).
    units : dict of str to str, optional
        Units of state and control names for the axis labels ("h": "m").
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        States as lines through the nodes, controls as steps; dashed vertical lines at
        the junctions, each labelled with its time.
    """
    phases = tsol.phases
    names = list(states) if states is not None else list(tsol.state_names)
    for name in names:
        if not all(name in s.state_names for s in phases):
            raise OCPDefinitionError(
                f"`states` names {name!r}, which not every phase has; common states: "
                f"{list(tsol.state_names)}")
    labels = (list(phase_names) if phase_names is not None
              else [f"phase {k}" for k in range(len(phases))])
    if len(labels) != len(phases):
        raise OCPDefinitionError(
            f"`phase_names` must have {len(phases)} entries, got {len(labels)}")
    controls: list[str] = []
    for s in phases:
        controls.extend(c for c in s.control_names if c not in controls)
    rows = len(names) + len(controls)
    fig = Figure(figsize=(7.5, 1.9 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    colors = [f"C{k}" for k in range(len(phases))]
    for ax, name in zip(axes, names):
        for s, lab, c in zip(phases, labels, colors):
            ax.plot(s.t, s.state(name), "-", color=c, marker=".", ms=3, label=lab)
        ax.set_ylabel(axis_label(name, units))
    for ax, name in zip(axes[len(names):], controls):
        for s, lab, c in zip(phases, labels, colors):
            if name in s.control_names:
                u = s.control(name)
                ax.step(s.t, list(u) + [u[-1]], where="post", color=c, label=lab)
        ax.set_ylabel(axis_label(name, units))
    for k, t in enumerate(tsol.start_times[1:], start=1):
        for j, ax in enumerate(axes):
            ax.axvline(t, color="0.4", ls="--", lw=0.8,
                       label=f"junction {labels[k - 1]} → {labels[k]} (t = {t:.3g} s)"
                       if j == 0 else None)
    for ax in axes:
        ax.grid(alpha=0.3)
    legend_outside(axes[0])
    axes[-1].set_xlabel("time t [s]")
    if title:
        fig.suptitle(title)
    return fig
