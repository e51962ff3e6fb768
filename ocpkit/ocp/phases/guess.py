"""The default guess of a `Trajectory`: straight lines through the phases' fixed states.

A phase on its own guesses a state that is fixed at one end only as constant; in a
trajectory that state is usually fixed in another phase (the brachistochrone's first phase
leaves (0, 10), its second reaches (10, 5)). For each state that every phase has, the fixed
initial and final values of all phases are anchors in physical time (the phases laid end
to end with their guessed durations); a phase with a state free at one of its ends guesses
it by linear interpolation between the anchors (constant beyond the first and the last).
A phase whose states are all fixed at both ends keeps its own default guess.
"""

from __future__ import annotations

import numpy as np

__all__ = ["linked_guesses"]


def _fixed_both_ends(ocp, names) -> bool:
    idx = [ocp.model.state_names.index(n) for n in names]
    st = ocp.statement
    return all(i in st.initial and i in st.final for i in idx)


def linked_guesses(phases: list, given: list) -> list:
    """`given` with each None entry replaced by a dict guess ``{"x": x(t)}`` where the
    anchors tell more than the phase's own default (see the module docstring).
    """
    names = [n for n in phases[0].model.state_names
             if all(n in o.model.state_names for o in phases)]
    if len(phases) == 1 or not names:
        return list(given)
    starts = np.concatenate([[0.0], np.cumsum([float(o.horizon.guess) for o in phases])])
    anchors: dict[str, list] = {n: [] for n in names}
    for o, t0, t1 in zip(phases, starts[:-1], starts[1:]):
        for n in names:
            i, st = o.model.state_names.index(n), o.statement
            if i in st.initial:
                anchors[n].append((t0, st.initial[i]))
            if i in st.final:
                anchors[n].append((t1, st.final[i]))
    out = list(given)
    for k, (o, g) in enumerate(zip(phases, given)):
        if g is not None or _fixed_both_ends(o, names):
            continue
        default = o.default_guess()
        lines = {}
        for n in names:
            pts = sorted(anchors[n])
            if pts:
                lines[o.model.state_names.index(n)] = (np.array([p[0] for p in pts]),
                                                       np.array([p[1] for p in pts]))
        if not lines:
            continue
        t0, tf = starts[k], float(o.horizon.guess)

        def x_of(t, o=o, t0=t0, tf=tf, lines=lines, default=default):
            row = np.asarray(default.X(np.array([t / tf])), dtype=float)[0].copy()
            for i, (ts, vs) in lines.items():  # the phase's own fixed values are anchors
                row[i] = np.interp(t0 + t, ts, vs)
            return row

        out[k] = {"x": x_of}
    return out
