"""The algebraic states of a DAE plan at its nodes (`Solution.algebraic`).

Imports nothing of `solution`, which calls it: `sol` is a `Solution`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..._validation import check_name
from ...errors import OCPDefinitionError
from .resimulate import _model_parameters

__all__ = ["algebraic_at_nodes", "algebraic_start"]


def algebraic_at_nodes(sol: Any, name: str) -> NDArray[np.float64]:
    """Algebraic state `name` at the nodes, shape (N+1,).

    The root of the algebraic equations at each node's state and control, by Newton's
    method started from the plan's own algebraic states nearest the node (from 0 when the
    plan has none, a loaded solution), with the model parameters the plan was solved with.
    """
    model = sol.model
    if model is None or not getattr(model, "nz", 0):
        raise OCPDefinitionError(
            "`sol.algebraic` needs a solution of a DAE model (with `algebraics`)")
    i = check_name(name, model.algebraic_names, "algebraic state")
    pm, _ = _model_parameters(sol)
    K, nz = sol.t.size, model.nz
    u = np.asarray(sol.u_at(sol.t), dtype=float)
    if u.shape != (model.nu, K):  # `u_at` time-major: (K, nu)
        u = u.reshape(K, model.nu).T
    z0 = _starts(sol, K, nz)
    pms = np.tile(np.reshape(pm, (-1, 1)), (1, K))
    args = np.vstack([sol.x.T, u, pms, np.zeros((model.nd, K))])
    Z = model.z_root.map(K)(z0, args)
    return np.asarray(Z, dtype=float).reshape(nz, K)[i].copy()


def _starts(sol: Any, K: int, nz: int) -> np.ndarray:
    """Newton starts (nz, K): the plan's algebraic-state variables nearest each node (an
    interval's stage block gives its first stage at the interval's start, its last at the
    end; a collocation point its own).
    """
    nlp = sol._nlp() if sol._nlp is not None else None
    if nlp is None or sol._w is None or not nlp.maps.z_blocks:
        return np.zeros((nz, K))
    tau = nlp.node_tau
    taus, vals = [], []
    for start, n, t in nlp.maps.z_blocks:
        block = sol._w[start:start + n].reshape(-1, nz)
        taus.append(t)
        vals.append(block[0])
        if block.shape[0] > 1:  # the stages of one shooting interval
            k = int(np.searchsorted(tau, t + 1e-12)) - 1
            taus.append(tau[min(k + 1, tau.size - 1)] - 1e-9)
            vals.append(block[-1])
    nearest = np.abs(np.array(taus)[None, :] - tau[:, None]).argmin(axis=1)
    return np.array(vals)[nearest].T


def algebraic_start(nlp: Any, w0: np.ndarray, guess: Any, pv: np.ndarray,
                    v0: np.ndarray) -> None:
    """Start a DAE's algebraic-state variables consistent with the guess: at each block's
    time, the root of the algebraic equations at the guess's state and control (Newton
    from 0; a block whose root is not found keeps 0).
    """
    spec = nlp.spec
    model = spec.model
    if isinstance(spec.p_model, ca.DM):
        pm = np.asarray(spec.p_model, dtype=float).ravel()
    else:
        pm = np.asarray(ca.Function("p_model", [spec.p, spec.v], [spec.p_model])(pv, v0),
                        dtype=float).ravel()
    d0 = np.zeros(model.nd)
    for start, n, tau in nlp.maps.z_blocks:
        t = np.array([tau])
        try:
            z = np.asarray(model.z_of(guess.X(t)[0], guess.U(t)[0], pm, d0), dtype=float)
        except RuntimeError:  # Newton failed from 0: leave this block at 0
            continue
        if np.all(np.isfinite(z)):
            w0[start:start + n] = np.tile(z.ravel(), n // model.nz)
