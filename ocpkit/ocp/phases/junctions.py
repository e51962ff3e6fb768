"""Rows that join two consecutive phases of a `Trajectory`.

At the junction of phases ``i`` and ``j = i + 1``: same-named states are continuous
(``x_j(0) = x_i(N_i)``), design variables of the same name are one (``v_j = v_i``), and the
user's `Trajectory.link` relations hold (added by `ocpkit.ocp.phases.assembly`). Time
needs no row: phase j's start time is the
sum of the earlier durations, substituted into its statement.

For a stage-wise solver (fatrop) these rows are the gap rows of phase i's last stage: one
row per state-like variable of phase j's first stage, in their order, each of the form
``next - expression of this stage``. A first-stage variable with no counterpart (a state
phase i lacks, phase j's own free duration, a carried copy) is matched by a *junction
control*, a free variable of phase i's last stage, so that the row still has that form.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError
from ..nlp.builder import PRIO_CONTROL

__all__ = ["junction_rows"]


def _layout_entries(layout) -> list[str]:
    out = []
    for name, n in layout:
        out.extend([name] * n if n == 1 else [f"{name}[{k}]" for k in range(n)])
    return out


def junction_rows(Pi, Pj, wi: ca.SX, wj: ca.SX, *, continuity: bool, stagewise: bool,
                  prefix: str, owners: dict, fixed: tuple = ({}, {})) -> tuple:
    """The junction rows between phase builds `Pi` and `Pj` (`ocpkit.ocp.phases.build`).

    Parameters
    ----------
    Pi, Pj : PhaseBuild
        The builds of the two phases, `Pi` the earlier.
    wi, wj : casadi.SX
        The two phases' variables.
    fixed : (dict, dict)
        Phase i's fixed final states and phase j's fixed initial states by name: a state
        fixed to the same value on both sides needs no continuity row (it would be a
        linearly dependent equality).
    continuity : bool
        Whether the states the two phases share are continuous across the junction.
    stagewise : bool
        Lay the junction out for a stage-structured solver (junction controls).
    prefix : str
        Prepended to every row label and error message.
    owners : dict of str to (PhaseBuild, SX)
        For each design-variable entry name, the earliest phase that has it and its
        variables (phase i's own entries included).

    Returns
    -------
    rows : casadi.SX, shape (m, 1)
    lb, ub : ndarray, shape (m,)
    labels : list of str
    jc : casadi.SX, shape (nj, 1)
        Junction controls (stage-wise only; empty otherwise).
    jc_src : ndarray of int, shape (nj,)
        Where in `wj` the variable sits that each junction control stands for.
    """
    si, sj = Pi.view.spec, Pj.view.spec
    names_i, names_j = si.model.state_names, sj.model.state_names
    Ni = Pi.view.transcription.N
    xf_i, x0_j = Pi.X[:, Ni], Pj.X[:, 0]
    entries_j = _layout_entries(sj.variable_layout)
    entries_i = _layout_entries(si.variable_layout)
    rows, labels, jc_parts, jc_src = [], [], [], []
    end_i, start_j = fixed
    joined = [n for n in names_j if n in names_i and continuity
              and not (n in end_i and n in start_j and end_i[n] == start_j[n])]

    def shared(e: str, k: int):
        """Row for design-variable entry `e` (index `k` in phase j's v), or None."""
        owner = owners.get(e)
        if owner is None or owner[0] is Pj:
            return None
        if e in entries_i and (stagewise or owner[0] is Pi):
            a = Pi.v_last[0] + entries_i.index(e)
            return wi[a]
        if stagewise:
            raise OCPDefinitionError(
                f"{prefix}design variable {e!r} is shared with a phase that is not the "
                f"previous one: this trajectory cannot be laid out stage-wise (fatrop); "
                f"declare it in every phase in between, or use solver='ipopt'")
        po, wo = owner
        entries_o = _layout_entries(po.view.spec.variable_layout)
        return wo[po.v_first[0] + entries_o.index(e)]

    if not stagewise:
        if continuity:
            for a, name in enumerate(names_j):
                if name in joined:
                    rows.append(x0_j[a] - xf_i[names_i.index(name)])
                    labels.append(f"{prefix}continuity of state {name} at the junction")
        if Pj.v_first is not None:
            for k, e in enumerate(entries_j):
                other = shared(e, k)
                if other is not None:
                    rows.append(wj[Pj.v_first[0] + k] - other)
                    labels.append(f"{prefix}design variable {e} shared with an earlier phase")
    else:
        n_jc = 0
        for kind, start, n, prio in Pj.stage0:
            if prio >= PRIO_CONTROL:  # controls and collocation states: no gap row
                continue
            for k in range(n):
                nxt = wj[start + k]
                other, what = None, ""
                if kind == "x" and names_j[k] in joined:
                    other = xf_i[names_i.index(names_j[k])]
                    what = f"continuity of state {names_j[k]} at the junction"
                elif kind == "v":
                    other = shared(entries_j[k], k)
                    what = f"design variable {entries_j[k]} shared with an earlier phase"
                if other is None:
                    jc = ca.SX.sym(f"jc{n_jc}")
                    jc_parts.append(jc)
                    jc_src.append(start + k)
                    n_jc += 1
                    other, what = jc, f"junction control {n_jc - 1} ({kind} {k})"
                rows.append(nxt - other)
                labels.append(prefix + what)
    lb = ub = np.zeros(len(rows))
    out = ca.vertcat(*rows) if rows else ca.SX(0, 1)
    jc = ca.vertcat(*jc_parts) if jc_parts else ca.SX(0, 1)
    return out, lb, ub.copy(), labels, jc, np.array(jc_src, int)
