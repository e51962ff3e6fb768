"""Re-simulation of a plan: how accurate is it really.

The plan's piecewise-constant controls are integrated through the model's continuous
dynamics with an accurate integrator (CVODES, or RK4 with many steps), and compared with the
plan's states; path constraints are checked on the fine grid, between the nodes too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..._validation import MAX_STEPS, check_int
from ...errors import OCPDefinitionError
from ..transcriptions.intervals import CVODES_OPTIONS

__all__ = ["Resimulation", "resimulate", "RESIM_METHODS"]

RESIM_METHODS = ("cvodes", "rk4")


@dataclass(frozen=True)
class Resimulation:
    """A plan's controls integrated accurately.

    Attributes
    ----------
    t : ndarray, shape (N * refine + 1,)
        The fine time grid.
    x : ndarray, shape (N * refine + 1, nx)
        Re-simulated states on it.
    node_error : float
        Largest state error against the plan at the nodes (infinity norm).
    final_error : float
        State error at the final time (infinity norm).
    max_path_violation : float or None
        Largest violation of a path constraint on the fine grid (None: none known).
    method : str
    refine : int
        Points per interval of the fine grid.
    max_path_relative : float or None
        The same violation of each row over ``1 + |bound|`` (what `ocpkit.ocp.solution.verdict`
        judges), or None.
    final_miss : dict of str to float
        The final-state error of each state by name (absolute), largest first.
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    node_error: float
    final_error: float
    max_path_violation: float | None
    method: str
    refine: int
    max_path_relative: float | None = None
    final_miss: dict | None = None

    def as_dict(self) -> dict:
        """The defect numbers (no arrays) as a JSON-ready dict."""
        return {"method": self.method, "refine": self.refine, "node_error": self.node_error,
                "final_error": self.final_error, "max_path_violation": self.max_path_violation,
                "max_path_relative": self.max_path_relative,
                "final_miss": None if self.final_miss is None else dict(self.final_miss)}

    def __repr__(self) -> str:
        from ..._repr import time_span

        path = "" if self.max_path_violation is None else (
            f", max_path_violation={self.max_path_violation:.3g}")
        return (f"Resimulation({self.method}, refine={self.refine}, {time_span(self.t)}, "
                f"node_error={self.node_error:.3g}, final_error={self.final_error:.3g}{path})")


def _interval_map(model, method: str, refine: int, roots: np.ndarray) -> ca.Function:
    """``F(x, c, h, p) -> X`` with X (nx, refine): states at the fine points of one interval.

    The control on the interval is the Lagrange polynomial through the values ``c``
    (nu x d, stacked by point) at `roots` of the normalized time ``s in [0, 1]``; one root
    means a constant control.
    """
    nx, nu, d = model.nx, model.nu, roots.size
    d0 = ca.DM.zeros(model.nd)
    sym = ca.SX if model.f.is_a("SXFunction") else ca.MX  # an MX model: MX throughout
    x, h, s = sym.sym("x", nx), sym.sym("h"), sym.sym("s")
    c = sym.sym("c", nu * d)
    p = sym.sym("p", model.np)

    def control(sv):
        out = 0
        for j in range(d):
            lj = 1
            for m in range(d):
                if m != j:
                    lj = lj * (sv - roots[m]) / (roots[j] - roots[m])
            out = out + lj * c[j * nu:(j + 1) * nu]
        return out

    if method == "cvodes":
        dae = {"x": x, "t": s, "p": ca.vertcat(c, h, p), "ode": h * model.f(x, control(s), p, d0)}
        grid = np.linspace(0.0, 1.0, refine + 1)[1:]
        integ = ca.integrator("resim", "cvodes", dae, 0.0, grid, dict(CVODES_OPTIONS))
        xm, cm, hm, pm = (ca.MX.sym(n, k)
                          for n, k in (("x", nx), ("c", nu * d), ("h", 1), ("p", model.np)))
        xf = integ(x0=xm, p=ca.vertcat(cm, hm, pm))["xf"]
        return ca.Function("resim", [xm, cm, hm, pm], [xf])
    sub = 4  # RK4 steps per fine point
    ds = 1.0 / (refine * sub)

    def rhs(xv, sv):
        return h * model.f(xv, control(sv), p, d0)

    xs, xk, sk = [], x, 0.0
    for _ in range(refine):
        for _ in range(sub):
            k1 = rhs(xk, sk)
            k2 = rhs(xk + ds / 2 * k1, sk + ds / 2)
            k3 = rhs(xk + ds / 2 * k2, sk + ds / 2)
            k4 = rhs(xk + ds * k3, sk + ds)
            xk = xk + ds / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            sk += ds
        xs.append(xk)
    return ca.Function("resim", [x, c, h, p], [ca.horzcat(*xs)])


def _model_parameters(sol: Any) -> tuple[np.ndarray, np.ndarray]:
    """The model's parameter values the plan was solved with (OCP parameters or design
    variables replace some), and the design variables, shape (nv,).
    """
    model, problem = sol.model, sol._problem
    if problem is None or getattr(problem[0], "dynamics", None) is None:
        return model.param_values, np.zeros(0)
    spec, pv = problem
    layout = spec.variable_layout
    vv = (np.concatenate([np.ravel(sol.variables[n]) for n, _ in layout]) if layout
          else np.zeros(0))
    if isinstance(spec.p_model, ca.DM):
        return np.asarray(spec.p_model, dtype=float).ravel(), vv
    fn = ca.Function("p_model", [spec.p, spec.v], [spec.p_model])
    return np.asarray(fn(pv, vv), dtype=float).ravel(), vv


def resimulate(sol: Any, method: str = "cvodes", refine: int = 10) -> Resimulation:
    """Integrate `sol`'s controls from its initial state and measure the defect.

    Parameters
    ----------
    sol : Solution
        A plan with its model (``sol.model``).
    method : {"cvodes", "rk4"}
        CVODES with tolerances 1e-10, or RK4 with ``4 * refine`` steps per interval. The
        controls are the plan's: piecewise constant, or the collocation polynomials.
    refine : int
        Fine-grid points per interval (>= 1).
    """
    if method not in RESIM_METHODS:
        raise OCPDefinitionError(
            f"`method` must be one of {', '.join(map(repr, RESIM_METHODS))}, got {method!r}")
    refine = check_int(refine, "refine", 1, MAX_STEPS)
    intervals = max(len(sol.t) - 1, 1)
    if intervals * refine > MAX_STEPS:
        raise ValueError(
            f"`refine` x intervals must be <= {MAX_STEPS:,} fine-grid points, got {refine:,} x "
            f"{intervals:,} = {refine * intervals:,}"
        )
    model = sol.model
    if model is None:
        spec = sol._model_spec
        if spec is not None and spec.get("class") is None:
            raise OCPDefinitionError(
                f"`sol` was loaded from a file and its model {spec.get('name')!r} is a user "
                "Model, which a file cannot carry: set `sol.model` to that model, then "
                "re-simulate")
        raise OCPDefinitionError("`sol` has no model (`sol.model` is None): cannot re-simulate")
    if sol.u_points is not None:
        roots, values = sol.u_points  # (d,), (N, d, nu)
    else:
        roots, values = np.array([0.5]), sol.u[:, None, :]
    F = _interval_map(model, method, refine, roots)
    pm, vv = _model_parameters(sol)
    x = sol.x[0].copy()
    fine_t, fine_x = [sol.t[0]], [x.copy()]
    node_err = 0.0
    for k in range(sol.N):
        h = float(sol.t[k + 1] - sol.t[k])
        X = np.asarray(F(x, values[k].ravel(), h, pm)).reshape(model.nx, refine)
        fine_t.extend(sol.t[k] + h * np.arange(1, refine + 1) / refine)
        fine_x.extend(X.T)
        x = X[:, -1].copy()
        node_err = max(node_err, float(np.abs(x - sol.x[k + 1]).max()))
    t, xs = np.array(fine_t), np.array(fine_x)
    miss = np.abs(xs[-1] - sol.x[-1])
    final_err = float(miss.max())
    names = list(sol.state_names) if len(sol.state_names) == miss.size else [
        f"x[{i}]" for i in range(miss.size)]
    order = np.argsort(-np.where(np.isfinite(miss), miss, np.inf), kind="stable")
    final_miss = {names[i]: float(miss[i]) for i in order}
    viol = relative = None
    problem = sol._problem
    if problem is not None and problem[0].path is not None:
        spec, pv = problem
        us = sol.u_at(np.minimum(t, sol.t[-1]))  # (K, nu)
        G = spec.path.map(xs.shape[0])
        g = np.asarray(G(xs.T, us.T, t[None, :], pv, vv))
        lb, ub = spec.path_lb[:, None], spec.path_ub[:, None]
        viol = float(np.maximum(np.maximum(lb - g, g - ub), 0.0).max())
        with np.errstate(invalid="ignore"):
            low = np.where(np.isfinite(lb), (lb - g) / (1.0 + np.abs(lb)), 0.0)
            high = np.where(np.isfinite(ub), (g - ub) / (1.0 + np.abs(ub)), 0.0)
        relative = float(np.maximum(np.maximum(low, high), 0.0).max())
    return Resimulation(t, xs, node_err, final_err, viol, method, refine, relative, final_miss)
