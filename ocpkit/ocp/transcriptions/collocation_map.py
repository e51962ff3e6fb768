"""One collocation interval as an SX function, evaluated on all intervals at once.

`DirectCollocation` builds the same expressions on every interval: the collocation defects
``h f(x_j, u_j) - sum_r C[r, j] x_r``, the algebraic equations of a DAE, the path
constraints and the quadrature terms at the points, and the polynomial's end value. Written
interval by interval in Python, each of these is a chain of small symbolic operations (most of
a collocation build at large N). Here they are written once, on symbols, as
``interval(x_k, X_c, U_c, Z_c, h, t_k, p, v)``; its ``map`` over the N intervals, called on
the NLP's variables, returns every interval's expressions in one CasADi call. The operations,
and their order inside an interval, are those of the interval-by-interval code, so the NLP's
expressions evaluate to the same numbers.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from ..statement.spec import ProblemSpec

__all__ = ["IntervalTerms", "interval_function", "all_intervals"]


class IntervalTerms(NamedTuple):
    """What `all_intervals` returns, one entry per interval ``k`` (lists of length N).

    Attributes
    ----------
    defects, alg, path : list of list of SX
        Per interval, per collocation point ``j = 1..d``: the defect (nx, 1), the algebraic
        equations (nz, 1) and the path constraint values (m, 1) (empty lists when the
        problem has none).
    running : SX or 0
        The running cost: the sum of the quadrature terms ``B[j] h L`` of every point,
        interval after interval, point after point (0 without a running cost).
    q : list of SX
        Per interval: the quadrature of the integrals (nE, 1).
    x_end : list of SX
        Per interval: the polynomial's end value (nx, 1).
    u_avg : list of SX
        Per interval: the quadrature average of the points' controls (nu, 1).
    """

    defects: list
    alg: list
    path: list
    running: Any
    q: list
    x_end: list
    u_avg: list


def interval_function(spec: ProblemSpec, coefficients: tuple, *, path: bool) -> ca.Function:
    """``interval(xk, Xc, Uc, Zc, h, tk, p, v)`` of one collocation interval, in SX.

    Parameters
    ----------
    spec : ProblemSpec
        The problem (SX functions: dynamics, running cost, path, integrand, DAE).
    coefficients : tuple
        ``(root, C, D, B)`` of `ocpkit.ocp.transcriptions.collocation.collocation_coefficients`.
    path : bool
        Whether the path constraints hold at the collocation points.

    Returns
    -------
    casadi.Function
        Inputs: ``xk`` (nx, 1), ``Xc`` (nx, d), ``Uc`` (nu, d), ``Zc`` (nz, d), ``h``, ``tk``
        (1, 1), ``p`` (np, 1), ``v`` (nv, 1). Outputs: ``defects`` (nx, d), ``alg`` (nz, d),
        ``path`` (m, d), ``cost`` (1, d), ``q`` (nE, 1), ``x_end`` (nx, 1), ``u_avg`` (nu, 1).
    """
    root, C, D, B = coefficients
    d = len(root) - 1
    model = spec.model
    nx, nu, nz = model.nx, model.nu, int(spec.nz)
    xk = ca.SX.sym("xk", nx)
    Xc = ca.SX.sym("Xc", nx, d)
    Uc = ca.SX.sym("Uc", nu, d)
    Zc = ca.SX.sym("Zc", nz, d)
    h, tk = ca.SX.sym("h"), ca.SX.sym("tk")
    p = ca.SX.sym("p", spec.p.numel())
    v = ca.SX.sym("v", spec.v.numel())
    xc = [xk] + [Xc[:, j] for j in range(d)]
    defects, alg, paths, cost = [], [], [], []
    qk = 0
    m = spec.path_lb.size if (path and spec.path is not None) else 0
    for j in range(1, d + 1):
        uj = Uc[:, j - 1]
        xp = sum(C[r, j] * xc[r] for r in range(d + 1))
        t_j = tk + root[j] * h if spec.uses_time else 0.0
        if nz:
            assert spec.dynamics_z is not None and spec.alg is not None  # nz > 0
            zj = Zc[:, j - 1]
            xdot = spec.dynamics_z(xc[j], zj, uj, p, v)
            alg.append(spec.alg(xc[j], zj, uj, p, v))
        else:
            assert spec.dynamics is not None  # an ODE has its dynamics function
            xdot = spec.dynamics(xc[j], uj, p, v)
        defects.append(h * xdot - xp)
        if spec.running is not None:
            cost.append(B[j] * h * spec.running(xc[j], uj, t_j, p, v))
        if spec.integrand is not None:
            qk = qk + B[j] * h * spec.integrand(xc[j], uj, t_j, p, v)
        if m:
            assert spec.path is not None  # m > 0
            paths.append(spec.path(xc[j], uj, t_j, p, v))
    x_end = sum(D[r] * xc[r] for r in range(d + 1))
    u_avg = sum(B[j] * Uc[:, j - 1] for j in range(1, d + 1))
    nE = int(spec.nE)
    q = ca.reshape(ca.SX(qk), nE, 1) if nE else ca.SX(0, 1)
    out = [ca.horzcat(*defects),
           ca.horzcat(*alg) if alg else ca.SX(0, d),
           ca.horzcat(*paths) if paths else ca.SX(0, d),
           ca.horzcat(*cost) if cost else ca.SX(0, d),
           q, x_end, u_avg]
    return ca.Function("collocation_interval", [xk, Xc, Uc, Zc, h, tk, p, v], out,
                       ["xk", "Xc", "Uc", "Zc", "h", "tk", "p", "v"],
                       ["defects", "alg", "path", "cost", "q", "x_end", "u_avg"])


def _columns(M: ca.SX, N: int, width: int) -> list:
    """`M` (rows, N*width) as N blocks of `width` columns, each split into its columns."""
    if M.size1() == 0:
        return [[] for _ in range(N)]
    cols = ca.horzsplit(M)
    return [cols[k * width:(k + 1) * width] for k in range(N)]


def all_intervals(fn: ca.Function, N: int, d: int, xk: ca.SX, Xc: ca.SX, Uc: ca.SX, Zc: ca.SX,
                  h: ca.SX, tk: ca.SX, p: ca.SX, v: ca.SX) -> IntervalTerms:
    """`fn` (`interval_function`) on the N intervals at once, split per interval.

    Parameters
    ----------
    fn : casadi.Function
        One interval.
    N, d : int
        Intervals and collocation points.
    xk : SX, shape (nx, N)
        The node states at the intervals' starts.
    Xc, Uc, Zc : SX, shapes (nx, N*d), (nu, N*d), (nz, N*d)
        The collocation states, controls and algebraic states, interval after interval.
    h, tk : SX, shape (1, N)
        The step lengths and the start times.
    p : SX, shape (np, 1)
        The parameters (the same on every interval).
    v : SX, shape (nv, 1) or (nv, N)
        The design variables (one column shared, or one per interval).
    """
    out = fn.map(N)(xk, Xc, Uc, Zc, h, tk, p, v)
    defects, alg, path, cost, q, x_end, u_avg = out
    # sum2 adds the terms left to right, as ``J = J + term`` point after point does
    running = ca.sum2(cost) if cost.size1() else 0
    return IntervalTerms(
        defects=_columns(defects, N, d), alg=_columns(alg, N, d), path=_columns(path, N, d),
        running=running,
        q=list(ca.horzsplit(q)) if q.size1() else [ca.SX(0, 1)] * N,
        x_end=ca.horzsplit(x_end), u_avg=ca.horzsplit(u_avg))


def as_row(values: list) -> ca.SX:
    """Numbers or SX scalars side by side, shape (1, len(values))."""
    if all(isinstance(x, (int, float, np.floating)) for x in values):
        return ca.SX(ca.DM(np.asarray(values, dtype=float)).T)
    return ca.horzcat(*[ca.SX(x) if not isinstance(x, ca.SX) else x for x in values])
