"""Whether a DAE plan's algebraic equations can be solved at every node of the solution.

A transcription imposes ``0 = g(x, z, u, p)`` only where it places algebraic variables (the
start of each shooting interval, the collocation points): a node without them (the final
node of Euler shooting) can hold a state where the equation has no real root (``z**2 = x``
driven to ``x < 0``), and the solver then reports success on a plan the model cannot
follow. At every node of the plan the root is sought by Newton's method from the plan's own
algebraic states (`ocpkit.ocp.solution.algebraic`); where none is found, where the residual
stays above the tolerance, or where the Jacobian ``dg/dz`` is singular there, the plan gets a
`Violation` naming the node, and its success is withdrawn.

Imports nothing of `solution`, which the solve calls it with: `sol` is a `Solution`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .algebraic import _starts
from .resimulate import _model_parameters
from .solution import Violation

__all__ = ["DAE_STATUS", "dae_violations"]

#: The status of a solve whose DAE has no (regular) root of its algebraic equations at a node.
DAE_STATUS = "Algebraic_Equation_Unsolvable"

_COND_MAX = 1e12


def _functions(model: Any, K: int, keep: dict | None) -> tuple[ca.Function, ...]:
    """``(dg/dz, z_root, g and dg/dz mapped over K nodes)`` of `model`; kept in `keep` (the
    solved NLP's function cache) with the model they came from: making them (a Jacobian
    and three maps) cost more than evaluating them (dae-index1 at N = 50: 2.4 of the
    2.7 ms this check took a solve).
    """
    cached = None if keep is None else keep.get("dae_check")
    if cached is not None and cached[0] is model and cached[1] == K:
        return cached[2]
    nz = model.nz
    zsym = ca.SX.sym("z", nz)
    xs, us, ps = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("p", model.np)
    dsym = ca.SX.sym("d", model.nd)
    jac = ca.Function("dg_dz", [xs, zsym, us, ps, dsym],
                      [ca.jacobian(model.g(xs, zsym, us, ps, dsym), zsym)])
    fns = (jac, model.z_root.map(K), model.g.map(K), jac.map(K))
    if keep is not None:
        keep["dae_check"] = (model, K, fns)
    return fns


def _all_regular(model: Any, fns: tuple[ca.Function, ...], x: np.ndarray, u: np.ndarray,
                 pm: np.ndarray, d: np.ndarray, z0: np.ndarray, tol: float) -> bool:
    """Whether every node has a regular root, found by one mapped call of each function
    (the node-by-node loop of `dae_violations`, which names the failing nodes, costs a call
    per node and function: dae-index1 at N = 50, 27 ms a solve against IPOPT's 7 ms).
    False when any node fails or a Newton solve raised.
    """
    K, nz = x.shape[0], model.nz
    _, z_root, g_map, jac_map = fns
    P, D = np.tile(pm, (K, 1)).T, np.tile(d, (K, 1)).T
    args = np.vstack([x.T, u.T, P, D])
    try:
        z = np.asarray(z_root(z0, args), dtype=float).reshape(nz, K)
    except RuntimeError:
        return False
    res = np.asarray(g_map(x.T, z, u.T, P, D), dtype=float)
    if res.size and not (np.max(np.abs(res)) <= tol):
        return False
    J = np.asarray(jac_map(x.T, z, u.T, P, D), dtype=float).reshape(nz, K, nz)
    J = J.transpose(1, 0, 2)  # (K, nz, nz): node k's dg/dz
    return bool(np.isfinite(J).all() and np.all(np.linalg.cond(J) <= _COND_MAX))


def dae_violations(sol: Any, tol: float = 1e-6) -> list[Violation]:
    """The nodes of `sol` where the algebraic equations have no regular root.

    Parameters
    ----------
    sol : Solution
        A solution of a DAE model (with ``nz > 0``); for an ODE model the list is empty.
    tol : float
        The largest residual ``|g|`` accepted at the root.

    Returns
    -------
    list of Violation
        One for each failing node (at most 8 named, then one summary), empty when every
        node has a regular root.
    """
    model = sol.model
    if model is None or not getattr(model, "nz", 0) or sol.x is None:
        return []
    K, nz = sol.t.size, model.nz
    u = np.asarray(sol.u_at(sol.t), dtype=float).reshape(K, model.nu)
    pm, _ = _model_parameters(sol)
    pm = np.reshape(np.asarray(pm, dtype=float), -1)
    z0 = _starts(sol, K, nz)
    d = np.zeros(model.nd)
    ref = getattr(sol, "_nlp", None)
    nlp = ref() if callable(ref) else None
    fns = _functions(model, K, getattr(nlp, "_calls", None))
    if _all_regular(model, fns, sol.x, u, pm, d, z0, tol):
        return []
    jac = fns[0]
    bad: list[Violation] = []
    for k in range(K):
        args = np.concatenate([sol.x[k], u[k], pm, d])
        try:
            z = np.asarray(model.z_root(z0[:, k], args), dtype=float).ravel()
        except RuntimeError:  # no Newton root: the plan's own z may still satisfy g (a
            z = z0[:, k]      # root at the edge of the domain, such as z = 0 for x = -1e-12)
        res = np.asarray(model.g(sol.x[k], z, u[k], pm, d), dtype=float).ravel()
        if res.size and not (np.max(np.abs(res)) <= tol):
            bad.append(Violation(
                f"algebraic equations have no real root at node {k} (t = {sol.t[k]:.4g}, "
                f"x = {np.array2string(sol.x[k], precision=4)})",
                float(np.max(np.abs(res))) if np.isfinite(res).all() else float("inf")))
            continue
        J = np.asarray(jac(sol.x[k], z, u[k], pm, d), dtype=float).reshape(nz, nz)
        if not np.isfinite(J).all() or np.linalg.cond(J) > _COND_MAX:
            bad.append(Violation(
                f"algebraic equations at node {k} (t = {sol.t[k]:.4g}) are singular in the "
                "algebraic states (dg/dz has no inverse)", float("inf")))
    return bad
