"""Multipliers carried from a solution on one mesh to the NLP of another (cross-mesh warm starts).

A solution on N = 25 is a good start for N = 200 only if the solver is also told where it
stands: an interior-point method started with a small barrier parameter, at an
interpolated point but with zero multipliers, walks far before it converges. Every row and
variable of an ocpkit NLP has a label (``"continuity of x at interval 7"``, ``"control"`` at
node 7), so multipliers can be matched by family and interpolated in time:

- dynamics rows (continuity, collocation) and their time-continuity rows carry the costate,
  which does not depend on the step length: interpolated as they are;
- bound multipliers of states and controls are densities times the step length (the cost
  is a sum of ``h * L``): divided by the old step, interpolated, times the new step;
- path-constraint multipliers are zero: where a constraint is touched at single nodes (an
  obstacle), its multipliers are spikes that do not interpolate (carrying them cost
  iterations on P1 in every case tried);
- single rows (initial and final states) and the free final time's bound keep their values.

P1, IPOPT, from N = 25 to 200: 8 iterations against 16 from the interpolated primal point
alone; from N = 100 to 50: 4 against 11.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

__all__ = ["DualLayout", "dual_layout", "transfer_duals"]

_AT = re.compile(r"^(?P<family>.*?) at (?P<kind>interval|node) (?P<k>\d+)(?P<rest>.*)$")
_ZEROED = ("path constraint",)


@dataclass(frozen=True)
class DualLayout:
    """Where each multiplier of one NLP sits: family, time in [0, 1], step length.

    Attributes
    ----------
    row_family, col_family : ndarray of str, shapes (ng,), (nw,)
    row_tau, col_tau : ndarray, shapes (ng,), (nw,)
    col_h : ndarray, shape (nw,)
        The step length of each variable's interval (bound multipliers scale with it).
    """

    row_family: np.ndarray
    row_tau: np.ndarray
    col_family: np.ndarray
    col_tau: np.ndarray
    col_h: np.ndarray


def dual_layout(maps, node_tau: np.ndarray) -> DualLayout:
    """The `DualLayout` of an NLP from its index maps and node positions (shape (N+1,))."""
    tau_n = np.asarray(node_tau, dtype=float)
    steps = np.diff(tau_n)
    N = steps.size
    fam, rtau = [], []
    for label in maps.row_labels:
        m = _AT.match(label)
        if m is None:
            fam.append(label)
            rtau.append(0.0)
            continue
        k = min(int(m["k"]), N)
        fam.append(f"{m['family']} @{m['kind']}{m['rest']}")
        if m["kind"] == "interval" and k < N:
            rtau.append(0.5 * (tau_n[k] + tau_n[k + 1]))
        else:
            rtau.append(tau_n[k])
    cfam, ctau, ch = [], [], []
    seen: dict[tuple, int] = {}
    ix = iu = 0
    for _start, n, label, node, kind in maps.var_labels:
        occurrence = seen.get((label, node), 0)
        seen[(label, node)] = occurrence + 1
        if kind == "x":
            t = float(maps.x_tau[ix])
            ix += 1
        elif kind == "u":
            t = float(maps.u_tau[iu])
            iu += 1
        else:
            t = float(tau_n[min(node, N)])
        h = float(steps[min(node, N - 1)]) if N else 1.0
        for j in range(n):
            cfam.append(f"{label}#{occurrence}:{j}")
            ctau.append(t)
            ch.append(h if kind in ("x", "u") else 1.0)
    return DualLayout(np.array(fam), np.array(rtau), np.array(cfam), np.array(ctau),
                      np.array(ch))


def _carry(old_family, old_tau, old_vals, new_family, new_tau, zeroed=()) -> np.ndarray:
    out = np.zeros(new_family.size)
    for family in np.unique(new_family):
        if family.startswith(zeroed):
            continue
        old = old_family == family
        if not old.any():
            continue
        new = new_family == family
        t, v = old_tau[old], old_vals[old]
        if t.size == 1:
            out[new] = v[0]
            continue
        order = np.argsort(t, kind="stable")
        out[new] = np.interp(new_tau[new], t[order], v[order])
    return out


def transfer_duals(old: DualLayout, lam_x: np.ndarray, lam_g: np.ndarray,
                   new: DualLayout) -> tuple[np.ndarray, np.ndarray]:
    """Multipliers of a solution on `old`'s mesh, carried to `new`'s.

    Parameters
    ----------
    old, new : DualLayout
        The layouts of the NLP solved and of the NLP to warm-start.
    lam_x : ndarray, shape (old nw,)
        Multipliers of the variable bounds on `old`.
    lam_g : ndarray, shape (old ng,)
        Multipliers of the constraint rows on `old`.

    Returns
    -------
    lam_x0 : ndarray, shape (new nw,)
    lam_g0 : ndarray, shape (new ng,)
    """
    lam_g0 = _carry(old.row_family, old.row_tau, np.asarray(lam_g, float), new.row_family,
                    new.row_tau, _ZEROED)
    density = np.asarray(lam_x, float) / old.col_h
    lam_x0 = _carry(old.col_family, old.col_tau, density, new.col_family, new.col_tau) * new.col_h
    return lam_x0, lam_g0
