"""`DirectCollocation`: Lagrange-polynomial collocation on every interval.

On interval k the state is the polynomial through ``x_k`` and ``d`` collocation states
``x_{k,1..d}`` at the roots of the Radau or Legendre polynomial of degree ``d``; the model's
dynamics hold at those roots, the polynomial's end value is ``x_{k+1}`` (continuity), and
the running cost is the collocation quadrature. Controls are piecewise constant.
"""

from __future__ import annotations

import copy

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..._validation import check_bool, check_int
from ...errors import OCPDefinitionError
from ..nlp.builder import NLP, PRIO_AUX, PRIO_DYNAMICS, PRIO_PATH, NLPBuilder
from ..statement.spec import ProblemSpec
from .base import Transcription
from .collocation_map import IntervalTerms, all_intervals, as_row, interval_function
from .control_shapes import ControlShape, check_shape
from .globals import Globals
from .interpolant import Interpolant

__all__ = ["DirectCollocation", "collocation_coefficients", "SCHEMES"]

SCHEMES = ("radau", "legendre")
PATH_AT = ("points", "nodes", "nodes+points")
MAX_DEGREE = 9


def collocation_coefficients(degree: int, scheme: str) -> tuple[np.ndarray, ...]:
    """Roots and coefficients of collocation on the unit interval.

    Returns
    -------
    tau : ndarray, shape (d+1,)
        0 followed by the d collocation roots.
    C : ndarray, shape (d+1, d+1)
        ``C[r, j]``: derivative at ``tau_j`` of the Lagrange basis polynomial of ``tau_r``.
    D : ndarray, shape (d+1,)
        Basis polynomials at 1 (continuity).
    B : ndarray, shape (d+1,)
        Quadrature weights: ``B[0] = 0`` and ``B[j]`` the integral over [0, 1] of the
        Lagrange basis polynomial of root j on the d roots alone (the Gauss or Radau rule).
    """
    tau = np.append(0.0, ca.collocation_points(degree, scheme))
    d = degree
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for r in range(d + 1):
        basis = np.poly1d([1.0])
        for j in range(d + 1):
            if j != r:
                basis *= np.poly1d([1.0, -tau[j]]) / (tau[r] - tau[j])
        D[r] = basis(1.0)
        deriv = np.polyder(basis)
        C[r] = [deriv(t) for t in tau]
    for r in range(1, d + 1):
        basis = np.poly1d([1.0])
        for j in range(1, d + 1):
            if j != r:
                basis *= np.poly1d([1.0, -tau[j]]) / (tau[r] - tau[j])
        B[r] = np.polyint(basis)(1.0)
    return tau, C, D, B


class DirectCollocation(Transcription):
    """Direct collocation with Lagrange polynomials of degree `degree` on each interval.

    Parameters
    ----------
    N : int
        Number of intervals, >= 1.
    degree : int, optional
        Collocation points per interval, 1 to 9 (default 3). Radau of degree d is exact
        for polynomials of degree 2d - 2 and converges at order 2d - 1; Legendre at 2d.
    scheme : {"radau", "legendre"}
        Collocation roots (default "radau", which includes the interval's end).
    mesh : array_like, shape (N,), optional
        Interval fractions of the horizon.
    path_at : {"points", "nodes", "nodes+points"}
        Where path constraints hold. "points" (default): at every collocation point, with
        the control collocated there: where states and controls are both variables, so a
        mixed state-control constraint holds wherever the solution is defined, and an
        equality path constraint means what a DAE's algebraic equation means (Radau's
        points include every node but the first, which the initial state fixes; Legendre's
        include no node). "nodes": at the nodes only, with the interval's average control
        (as the shooting methods do; cheaper, but a mixed constraint may be violated
        between nodes). "nodes+points": both.
    path_at_collocation : bool, optional
        Kept for old code: True means ``path_at="nodes+points"``.
    controls : {"collocated", "constant", "linear", "cubic"}
        "collocated" (default): a control value at every collocation point, so controls are
        polynomials of degree d - 1 on each interval (a linear optimal control is exact for
        d >= 2); "constant": one value per interval, as the shooting methods; "linear" and
        "cubic": continuous piecewise linear, or a C² cubic B-spline over the mesh (N >= 3),
        seen at the collocation points, bounded everywhere
        (`ocpkit.ocp.transcriptions.control_shapes`).

    Notes
    -----
    `Solution.u` holds one row per interval; with collocated controls it is their
    quadrature average over the interval (a convex combination, so it respects the
    bounds).
    """

    name = "dc"
    degree: int

    def __init__(self, N: int, degree: int = 3, scheme: str = "radau",
                 mesh: ArrayLike | None = None, path_at_collocation: bool = False,
                 controls: str = "collocated", path_at: str | None = None) -> None:
        super().__init__(N, mesh)
        self.degree = check_int(degree, "degree", 1)
        if self.degree > MAX_DEGREE:
            raise OCPDefinitionError(f"`degree` must be <= {MAX_DEGREE}, got {degree}")
        if not isinstance(scheme, str) or scheme not in SCHEMES:
            raise OCPDefinitionError(
                f"`scheme` must be one of {', '.join(map(repr, SCHEMES))}, got {scheme!r}")
        self.scheme = scheme
        path_at_collocation = check_bool(path_at_collocation, "path_at_collocation")
        if path_at is None:
            path_at = "nodes+points" if path_at_collocation else "points"
        elif path_at not in PATH_AT:
            raise OCPDefinitionError(
                f"`path_at` must be one of {', '.join(map(repr, PATH_AT))}, got {path_at!r}")
        elif path_at_collocation and path_at != "nodes+points":
            raise OCPDefinitionError(
                f"`path_at_collocation=True` contradicts `path_at={path_at!r}`: give one")
        self.path_at = path_at
        self.path_at_collocation = path_at != "nodes"
        if not isinstance(controls, str) or controls not in ("collocated", "constant",
                                                             "linear", "cubic"):
            raise OCPDefinitionError(
                f"`controls` must be one of 'collocated', 'constant', 'linear', 'cubic', "
                f"got {controls!r}")
        self.controls = controls if controls == "collocated" else check_shape(controls, N)

    def check_spec(self, spec: ProblemSpec) -> None:
        """Refuse ``at="substeps"`` path constraints with ``path_at="nodes"``."""
        if spec.path_substeps and self.path_at == "nodes":
            raise OCPDefinitionError(
                "`at='substeps'` holds a path constraint at the collocation points, which "
                "DirectCollocation(path_at='nodes') leaves out: use path_at='points' (the "
                "default) or 'nodes+points'")

    def method_key(self) -> tuple:
        """The class name, degree, scheme, ``path_at`` and control shape."""
        return super().method_key() + (self.degree, self.scheme, self.path_at, self.controls)

    def interpolant(self, nlp: NLP) -> Interpolant:
        """The states between the nodes: each interval's Lagrange polynomial through the node
        and the collocation states (found in `nlp`'s variables by their labels).
        """
        roots = collocation_coefficients(self.degree, self.scheme)[0]
        N, d, nx = self.N, self.degree, nlp.maps.x_idx.shape[1]
        idx: list[list[np.ndarray]] = [[] for _ in range(N)]
        for start, n, label, node, kind in nlp.maps.var_labels:
            if kind == "x" and label == "collocation state" and n == nx and 0 <= node < N:
                idx[node].append(np.arange(start, start + n))
        if not all(len(rows) == d for rows in idx):
            return Interpolant()
        return Interpolant(roots=roots, columns=np.array(idx, dtype=int).reshape(N, d, nx))

    @property
    def error_order(self) -> int:
        """``degree + 1``: the error of the collocation polynomial inside an interval."""
        return self.degree + 1

    def with_degree(self, degree: int) -> "DirectCollocation":
        """A copy of collocation degree `degree` (1 to 9), every other setting kept."""
        new = copy.copy(self)
        new.degree = check_int(degree, "degree", 1)
        if new.degree > MAX_DEGREE:
            raise OCPDefinitionError(f"`degree` must be <= {MAX_DEGREE}, got {degree}")
        return new

    # The base's plain class attribute is a flag that a subclass may set or compute; a
    # property here keeps it in step with `path_at` (the base is read, never written).
    @property
    def path_at_nodes(self) -> bool:  # type: ignore[override]
        """Whether the base class places path constraints at the nodes."""
        return self.path_at != "points"

    def __repr__(self) -> str:
        extra = "" if self.controls == "collocated" else f", controls={self.controls!r}"
        extra += "" if self.path_at == "points" else f", path_at={self.path_at!r}"
        return f"DirectCollocation(N={self.N}, degree={self.degree}, scheme={self.scheme!r}{extra})"

    #: Build every interval's expressions with one mapped SX function
    #: (`ocpkit.ocp.transcriptions.collocation_map`); False: interval by interval (always so
    #: for an MX problem). Both give the same expressions.
    vectorized = True

    def _transcribe(self, spec: ProblemSpec, nlp: NLPBuilder, Ts: list, gl: Globals) -> tuple:
        model, N, d = spec.model, self.N, self.degree
        nx = model.nx
        coefficients = collocation_coefficients(d, self.scheme)
        root, C, D, B = coefficients
        hs = self.step_lengths(spec, Ts)
        tau = self.tau
        xs = [nlp.variable(nx, "x", k, tau=tau[k], label="state", node=k) for k in range(N + 1)]
        names = model.state_names
        U: list = []
        Uc: list = []
        UC: list = []  # the control at each point, interval after interval
        XC: list = []  # the collocation states
        ZC: list = []  # the algebraic states (DAE)
        shape = None
        if self.controls in ("linear", "cubic"):  # a B-spline seen at the points
            shape = ControlShape(self.controls, tau)
            shape.check_layout("DirectCollocation", nlp, gl)
            coef, W = shape.coefficients(nlp, model.nu), shape.local_matrix(root[1:])
        for k in range(N):  # the variables, in the order the layout keeps
            tj = [tau[k] + root[j] * self.mesh[k] for j in range(d + 1)]
            if shape is not None:
                Pk = shape.values(coef, k, W)  # (nu, d)
                uc = [None] + [Pk[:, j] for j in range(d)]
                U.append(ca.mtimes(shape.values(coef, k), ca.DM(shape.average)))
            elif self.controls == "constant":
                uk = nlp.variable(model.nu, "u", k, tau=tau[k], label="control", node=k)
                uc = [uk] * (d + 1)
                U.append(uk)
            else:
                uc = [None] + [nlp.variable(model.nu, "u", k, tau=tj[j], label="control", node=k)
                               for j in range(1, d + 1)]
                U.append(None)  # the points' average, with the other interval terms
                Uc.extend(uc[1:])
            XC.extend(nlp.variable(nx, "x", k, tau=tj[j], label="collocation state", node=k,
                                   prio=PRIO_AUX) for j in range(1, d + 1))
            UC.extend(uc[1:])
            if spec.nz:
                ZC.extend(nlp.variable(spec.nz, "z", k, tau=tj[j], label="algebraic state",
                                       node=k, prio=PRIO_AUX) for j in range(1, d + 1))
        if self.vectorized and isinstance(xs[0], ca.SX):
            fn = interval_function(spec, coefficients, path=self.path_at_collocation)
            terms = all_intervals(
                fn, N, d, ca.horzcat(*xs[:N]), ca.horzcat(*XC), ca.horzcat(*UC),
                ca.horzcat(*ZC) if ZC else ca.SX(0, N * d),
                as_row([hs[k] for k in range(N)]),
                as_row([gl.t(k) if spec.uses_time else 0.0 for k in range(N)]),
                nlp.p, gl.V(range(N)))
        else:
            terms = self._intervals(spec, nlp, gl, xs, XC, UC, ZC, hs, coefficients)
        if self.controls == "collocated":
            U = terms.u_avg
        J = terms.running
        path = self.path_at_collocation and spec.path is not None
        m = spec.path_lb.size if path else 0
        for k in range(N):  # the interval's rows, point after point, in one block
            exprs, lbs, ubs, eqs, labels = [], [], [], [], []
            for j in range(1, d + 1):
                parts = [(terms.alg[k][j - 1] if spec.nz else None, None,
                          [f"algebraic equation of {n} at interval {k}, point {j}"
                           for n in model.algebraic_names]),
                         (terms.defects[k][j - 1], None,
                          [f"collocation of {n} at interval {k}, point {j}" for n in names]),
                         (terms.path[k][j - 1] if path else None,
                          (spec.path_lb, spec.path_ub, spec.path_eq),
                          [f"path constraint {i} at interval {k}, point {j}"
                           for i in range(m)])]
                for expr, bounds, rows in parts:
                    if expr is None:
                        continue
                    n = len(rows)
                    lb, ub, eq = bounds if bounds is not None else (
                        np.zeros(n), np.zeros(n), np.ones(n, bool))
                    exprs.append(expr)
                    lbs.append(np.asarray(lb, float).reshape(n))
                    ubs.append(np.asarray(ub, float).reshape(n))
                    eqs.append(np.asarray(eq, bool).reshape(n))
                    labels.extend(rows)
            nlp.constrain(ca.vertcat(*exprs), np.concatenate(lbs), np.concatenate(ubs),
                          equality=np.concatenate(eqs), stage=k, prio=PRIO_PATH, labels=labels)
            nlp.constrain(xs[k + 1] - terms.x_end[k], 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                          labels=[f"continuity of {n} at interval {k}" for n in names])
        if Uc:
            nlp.control_points = (root[1:], ca.horzcat(*Uc))
        if shape is not None:
            shape.attach(nlp, coef)
        return ca.horzcat(*xs), ca.horzcat(*U), J, (terms.q if spec.nE else None)

    def _intervals(self, spec: ProblemSpec, nlp: NLPBuilder, gl: Globals, xs: list, XC: list,
                   UC: list, ZC: list, hs: list, coefficients: tuple) -> IntervalTerms:
        """Every interval's expressions, interval by interval (MX problems)."""
        N, d = self.N, self.degree
        root, C, D, B = coefficients
        f = spec.dynamics
        out = IntervalTerms([], [], [], 0, [], [], [])
        for k in range(N):
            vk, h = gl.v(k), hs[k]
            xc = [xs[k]] + XC[k * d:(k + 1) * d]
            uc = [None] + UC[k * d:(k + 1) * d]
            defects, alg, path = [], [], []
            qk = 0
            for j in range(1, d + 1):
                xp = sum(C[r, j] * xc[r] for r in range(d + 1))
                t_j = gl.t(k) + root[j] * h if spec.uses_time else 0.0
                if spec.nz:  # a DAE: algebraic states at the point, their equations there
                    assert spec.dynamics_z is not None and spec.alg is not None  # nz > 0
                    zj = ZC[k * d + j - 1]
                    xdot = spec.dynamics_z(xc[j], zj, uc[j], nlp.p, vk)
                    alg.append(spec.alg(xc[j], zj, uc[j], nlp.p, vk))
                else:
                    assert f is not None  # an ODE has its dynamics function
                    xdot = f(xc[j], uc[j], nlp.p, vk)
                defects.append(h * xdot - xp)
                if spec.running is not None:
                    out = out._replace(running=out.running + B[j] * h * spec.running(
                        xc[j], uc[j], t_j, nlp.p, vk))
                if spec.integrand is not None:
                    qk = qk + B[j] * h * spec.integrand(xc[j], uc[j], t_j, nlp.p, vk)
                if self.path_at_collocation and spec.path is not None:
                    path.append(spec.path(xc[j], uc[j], t_j, nlp.p, vk))
            for part, value in zip(out[:3], (defects, alg, path)):
                part.append(value)
            out.q.append(qk)
            out.x_end.append(sum(D[r] * xc[r] for r in range(d + 1)))
            out.u_avg.append(sum(B[j] * uc[j] for j in range(1, d + 1)))
        return out
