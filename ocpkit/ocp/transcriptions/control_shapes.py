"""Control shapes of the shooting transcriptions: piecewise constant, linear or cubic.

A shaped control is a B-spline over the mesh, ``u(t) = sum_j c_j B_j(t)``, whose
coefficients ``c_j`` (nu each) are the NLP's control variables:

- ``"constant"``: degree 0, one coefficient per interval (the classical shooting control);
- ``"linear"``: degree 1 on the nodes, ``N + 1`` coefficients that are the node values, so
  the control is continuous and piecewise linear;
- ``"cubic"``: degree 3, a C² cubic B-spline with knots at the nodes (the knot vector
  extended by three intervals of the first and the last length on either side), ``N + 3``
  coefficients.

B-spline bases are nonnegative and sum to one, so ``u(t)`` is a convex combination of the
coefficients of its interval: bounding the coefficients (``bound_control``) bounds the
control everywhere, not only at the nodes.

Inside interval ``k`` the control is a polynomial in the normalized time ``s in [0, 1]``;
the integrators see it at their own stages through its values at `roots` (Lagrange
interpolation through ``len(roots)`` points, exact for a polynomial of that degree minus
one), and `ocpkit.ocp.solution.sampling` samples it the same way (``Solution.u_points``).

A stage-wise solver (fatrop) cannot take a shaped control: an interval reads the
coefficients of later stages. With sqpmethod a cubic converges best with
``solver_options={"convexify_strategy": "eigen-clip"}`` (its default regularization,
a Gershgorin bound, crawls on the coupled coefficients).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ...errors import OCPDefinitionError
from ..statement.spec import ProblemSpec
from .intervals import CVODES_OPTIONS

__all__ = ["SHAPES", "ControlShape", "check_shape", "shaped_interval_function"]

SHAPES = ("constant", "linear", "cubic")
_DEGREE = {"constant": 0, "linear": 1, "cubic": 3}
#: The fewest intervals each shape needs (a cubic spline on fewer than 3 intervals has no
#: interior knot at which its smoothness means anything).
MIN_INTERVALS = {"constant": 1, "linear": 1, "cubic": 3}


def check_shape(shape: object, N: int) -> str:
    """`shape` if it is a known control shape that `N` intervals can hold, else
    `OCPDefinitionError` naming ``controls``.
    """
    if not isinstance(shape, str) or shape not in SHAPES:
        raise OCPDefinitionError(
            f"`controls` must be one of {', '.join(map(repr, SHAPES))}, got {shape!r}")
    if N < MIN_INTERVALS[shape]:
        raise OCPDefinitionError(
            f"`controls={shape!r}` needs N >= {MIN_INTERVALS[shape]} intervals "
            f"({MIN_INTERVALS[shape] + 1} mesh points), got N = {N}")
    return shape


class ControlShape:
    """The B-spline of one shape over one mesh: where each coefficient acts, and the
    control's values at the roots of each interval.

    Parameters
    ----------
    shape : {"linear", "cubic"}
    tau : ndarray, shape (N+1,)
        Node positions in [0, 1].
    """

    def __init__(self, shape: str, tau: NDArray[np.float64]) -> None:
        self.shape, self.degree = shape, _DEGREE[shape]
        N = tau.size - 1
        self.N = N
        p = self.degree
        h0, h1 = tau[1] - tau[0], tau[-1] - tau[-2]
        if p == 1:  # clamped: the coefficients are the node values
            knots = np.concatenate([[tau[0]], tau, [tau[-1]]])
        else:
            knots = np.concatenate([tau[0] - h0 * np.arange(p, 0, -1), tau,
                                    tau[-1] + h1 * np.arange(1, p + 1)])
        self.knots = knots
        self.n_coef = knots.size - p - 1  # N + p
        self.tau = tau
        #: Sample points inside an interval: enough to fix a polynomial of degree p.
        self.roots = np.linspace(0.0, 1.0, p + 1)
        #: ``W[k]`` (d, p+1): the control at the roots of interval k from its p+1 coefficients.
        self.W = self.local_matrix(self.roots)
        # each interval's average: the Lagrange weights of the roots, integrated
        weights = np.zeros(p + 1)
        for j in range(p + 1):
            basis = np.poly1d([1.0])
            for m in range(p + 1):
                if m != j:
                    basis *= np.poly1d([1.0, -self.roots[m]]) / (self.roots[j] - self.roots[m])
            weights[j] = np.polyint(basis)(1.0)
        self.average = weights  # (d,): interval average from the values at the roots

    def local_matrix(self, roots: NDArray[np.float64]) -> NDArray[np.float64]:
        """``W[k]`` (len(roots), p+1): the control at `roots` (in [0, 1]) of interval k
        from the p+1 coefficients acting there, shape (N, len(roots), p+1).
        """
        tau, p, d = self.tau, self.degree, roots.size
        pts = (tau[:-1, None] + roots[None, :] * np.diff(tau)[:, None]).ravel()
        pts = np.clip(pts, tau[0], tau[-1])
        from scipy.interpolate import BSpline  # here: importing scipy.interpolate costs 0.6 s

        M = BSpline.design_matrix(pts, self.knots, p, extrapolate=p > 1).toarray()
        return np.stack([M[k * d:(k + 1) * d, k:k + p + 1] for k in range(self.N)])

    def coefficients(self, nlp, nu: int) -> list:
        """Declare the coefficients as control variables of `nlp`: a list of (nu, 1)."""
        ctau = self.coefficient_tau(self.tau)
        return [nlp.variable(nu, "u", self.coefficient_stage(j), tau=ctau[j],
                             label="control coefficient", node=self.coefficient_stage(j))
                for j in range(self.n_coef)]

    def coefficient_tau(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        """Where each coefficient acts most (its basis' centre), clipped to the horizon,
        shape (n_coef,): guesses are placed there.
        """
        centres = np.array([self.knots[j + 1:j + self.degree + 1].mean()
                            for j in range(self.n_coef)])
        return np.clip(centres, tau[0], tau[-1])

    def coefficient_stage(self, j: int) -> int:
        """The stage of coefficient `j` (its first interval, within 0..N)."""
        return int(min(max(j - (self.degree - 1) // 2, 0), self.N))

    def values(self, C: list, k: int, W: NDArray[np.float64] | None = None):
        """The control at the roots of interval `k`, shape (nu, d), from the coefficients
        `C` (a list of (nu, 1) symbols); `W` another `local_matrix` (default: `roots`).
        """
        local = ca.horzcat(*C[k:k + self.degree + 1])  # (nu, p+1)
        return ca.mtimes(local, ca.DM((self.W if W is None else W)[k].T))

    def attach(self, nlp, C: list) -> None:
        """Set ``nlp.control_points`` (the control at `roots` of every interval, for
        sampling) and ``nlp.node_controls`` (the control at each node).
        """
        points = [self.values(C, k) for k in range(self.N)]
        nlp.control_points = (self.roots.copy(), ca.horzcat(*points))
        nlp.node_controls = ca.horzcat(*[P[:, 0] for P in points], points[-1][:, -1])

    def check_layout(self, name: str, nlp, gl) -> None:
        """Refuse a stage-wise layout (fatrop): an interval reads later stages' coefficients."""
        if gl.stagewise:
            raise OCPDefinitionError(
                f"{name}(controls={self.shape!r}) cannot be laid out stage-wise (fatrop): "
                "each interval reads the control coefficients of the next ones, which "
                "couples non-adjacent stages; use solver='ipopt' or 'sqpmethod', or "
                "controls='constant'")


def _lagrange(roots: NDArray[np.float64], s):
    """Lagrange basis of `roots` at the symbol `s`: a list of expressions."""
    out = []
    for j, rj in enumerate(roots):
        b = 1
        for m, rm in enumerate(roots):
            if m != j:
                b = b * (s - rm) / (rj - rm)
        out.append(b)
    return out


def shaped_interval_function(spec: ProblemSpec, integrator: str, substeps: int,
                             roots: NDArray[np.float64]) -> ca.Function:
    """``Phi(x, Uk, h, t0, p, v, frac) -> (x_next, q)`` with a shaped control.

    ``Uk`` (nu * d): the control at the `roots` of the interval (column-major (nu, d)); the
    interval has length ``h`` and starts at ``t0``; the step integrates its first
    ``frac * h`` (1 in the NLP; less to sample between the nodes). Each integrator stage
    sees the control at its own normalized time ``s``; ``q`` as in `interval_function`.
    """
    model = spec.model
    nx, nu, nv, d = model.nx, model.nu, int(spec.v.numel()), roots.size
    sym = ca.MX if spec.mx else ca.SX
    x, Uk = sym.sym("x", nx), sym.sym("Uk", nu * d)
    h, t0, frac = sym.sym("h"), sym.sym("t0"), sym.sym("frac")
    p, v = (spec.p, spec.v) if sym is ca.SX else (sym.sym("p", spec.p.numel()), sym.sym("v", nv))
    U = ca.reshape(Uk, nu, d)
    nq = 1 + spec.nE
    span = frac * h

    def deriv(xs, s_norm):  # d/dtau of [x; q] at the normalized time tau of the step
        s = frac * s_norm
        u = sum((b * U[:, j] for j, b in enumerate(_lagrange(roots, s))), sym.zeros(nu))
        t = t0 + h * s
        assert spec.dynamics is not None  # an ODE: a DAE's shaped step is not built
        return ca.vertcat(span * spec.dynamics(xs, u, p, v),
                          span * spec.quadrature(xs, u, t, p, v))

    if integrator == "cvodes":
        xs, tau = ca.SX.sym("x", nx), ca.SX.sym("tau")
        Us, hs, t0s, fs = (ca.SX.sym("Uk", nu * d), ca.SX.sym("h"), ca.SX.sym("t0"),
                           ca.SX.sym("frac"))
        ps, vs = ca.SX.sym("p", spec.p.numel()), ca.SX.sym("v", nv)
        sU = ca.reshape(Us, nu, d)
        s = fs * tau
        u = sum((b * sU[:, j] for j, b in enumerate(_lagrange(roots, s))), ca.SX.zeros(nu))
        dyn = spec.dynamics if not spec.mx else None
        if dyn is None:
            raise OCPDefinitionError(
                "a shaped control with integrator='cvodes' needs a model with an SX form")
        ode = fs * hs * dyn(xs, u, ps, vs)
        quad = fs * hs * spec.quadrature(xs, u, t0s + hs * s, ps, vs)
        dae = {"x": xs, "t": tau, "p": ca.vertcat(Us, hs, t0s, ps, vs, fs), "ode": ode,
               "quad": quad}
        integ = ca.integrator("shaped_cvodes", "cvodes", dae, 0.0, 1.0,
                              dict(CVODES_OPTIONS, quad_err_con=True))
        xm, Um, hm, tm, fm = (ca.MX.sym("x", nx), ca.MX.sym("Uk", nu * d), ca.MX.sym("h"),
                              ca.MX.sym("t0"), ca.MX.sym("frac"))
        pm, vm = ca.MX.sym("p", spec.p.numel()), ca.MX.sym("v", nv)
        r = integ(x0=xm, p=ca.vertcat(Um, hm, tm, pm, vm, fm))
        return ca.Function("shaped_interval", [xm, Um, hm, tm, pm, vm, fm], [r["xf"], r["qf"]],
                           ["x", "Uk", "h", "t0", "p", "v", "frac"], ["x_next", "q"])
    z = ca.vertcat(x, sym.zeros(nq))
    dt = 1.0 / substeps
    for i in range(substeps):
        a = i * dt
        if integrator == "euler":
            z = z + dt * deriv(z[:nx], a)
        else:
            k1 = deriv(z[:nx], a)
            k2 = deriv(z[:nx] + dt / 2 * k1[:nx], a + dt / 2)
            k3 = deriv(z[:nx] + dt / 2 * k2[:nx], a + dt / 2)
            k4 = deriv(z[:nx] + dt * k3[:nx], a + dt)
            z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("shaped_interval", [x, Uk, h, t0, p, v, frac], [z[:nx], z[nx:]],
                       ["x", "Uk", "h", "t0", "p", "v", "frac"], ["x_next", "q"])


def transcribe_shaped(tr, spec: ProblemSpec, nlp, Ts: list, gl, *, states: bool) -> tuple:
    """The hook of a shooting transcription with a shaped control (`tr.controls` "linear"
    or "cubic"): B-spline coefficients as control variables, each interval integrated
    with its control polynomial; `states` says whether the node states are variables
    (multiple shooting) or expressions (single shooting). Returns ``(X, U, J, Q)`` with
    ``U`` the interval averages, and sets ``nlp.control_points`` (the control at the
    roots of every interval) and ``nlp.node_controls`` (the control at each node).
    """
    from ..nlp.builder import PRIO_DYNAMICS

    model, N, tau = spec.model, tr.N, tr.tau
    name = type(tr).__name__
    if spec.nz:
        raise OCPDefinitionError(
            f"{name}(controls={tr.controls!r}) cannot hold a DAE (algebraic states "
            f"{list(model.algebraic_names)}): use controls='constant' or DirectCollocation")
    shape = ControlShape(tr.controls, tau)
    shape.check_layout(name, nlp, gl)
    C = shape.coefficients(nlp, model.nu)
    hs = tr.step_lengths(spec, Ts)
    phi = shaped_interval_function(spec, tr.integrator, tr.substeps, shape.roots)
    names = model.state_names
    if states:
        xs = [nlp.variable(model.nx, "x", k, tau=tau[k], label="state", node=k)
              for k in range(N + 1)]
    else:
        xs = [nlp.variable(model.nx, "x", 0, tau=0.0, label="state", node=0)]
    J, Q, avg = 0, [], []
    x = xs[0]
    for k in range(N):
        Uk = shape.values(C, k)  # (nu, d)
        avg.append(ca.mtimes(Uk, ca.DM(shape.average)))
        x_next, q = phi(xs[k] if states else x, ca.vec(Uk), hs[k], gl.t(k), nlp.p, gl.v(k),
                        1.0)
        if states:
            nlp.constrain(xs[k + 1] - x_next, 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                          labels=[f"continuity of {n} at interval {k}" for n in names])
        else:
            x = x_next
            xs.append(x)
        J = J + q[0]
        Q.append(q[1:])
    shape.attach(nlp, C)
    from .substeps import constrain_substeps

    partial: dict = {}

    def shaped(j: int) -> ca.Function:
        if j not in partial:
            partial[j] = shaped_interval_function(spec, tr.integrator, j, shape.roots)
        return partial[j]

    constrain_substeps(tr, spec, nlp, ca.horzcat(*xs), hs, gl,
                       lambda k: (shape.values(C, k), shape.roots, shaped))
    return ca.horzcat(*xs), ca.horzcat(*avg), J, (Q if spec.nE else None)
