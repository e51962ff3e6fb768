"""Objective scaling for solvers that do none of their own (fatrop), as IPOPT's gradient-based rule.

IPOPT multiplies the objective by ``s = min(1, 100 / ||grad f(x0)||_inf)`` at the starting
point (``nlp_scaling_method = gradient-based``, ``nlp_scaling_max_gradient = 100``); fatrop
solves the problem as given. With stage costs whose gradients are near 1e3 (the quadrotor
MPC of the P3 benchmark, `ocpkit.bench.mpc_reference`: ``100 diag(1, .1, 1, .1, .1, .1)``
on a position error of 10) fatrop
ran to 2,957 iterations at ``tol = 1e-8`` without converging; with the objective times 0.1
it took 30 (IPOPT: 30 either way). Here the NLP handed to such a solver minimizes
``s * f`` with ``s`` an extra, last entry of its parameter vector, so that `s` is chosen per
solve from the starting point, as IPOPT does, without a rebuild. `ScaledCall` computes it,
scales the multipliers passed in, and unscales the objective and multipliers coming out,
so that everything outside sees the problem as stated. The scale is reported in the
solver's statistics (``"objective_scale"``, `SolveStats.objective_scale`). Which solvers
get it: `Solver.scale_objective`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..._casadi.fastcall import BufferedCall, PinnedCall
from .base import Solver
from .sanitize import sanitized_problem

__all__ = ["ObjectiveScaling", "objective_scaling", "MAX_GRADIENT"]

#: IPOPT's ``nlp_scaling_max_gradient`` and ``nlp_scaling_min_value``.
MAX_GRADIENT = 100.0
MIN_SCALE = 1e-8


@dataclass
class ObjectiveScaling:
    """The scale symbol of one NLP and its objective gradient.

    Attributes
    ----------
    sym : casadi.SX or casadi.MX, shape (1, 1)
        The scale, appended to the solver's parameters.
    grad : casadi.Function
        ``grad(w, p) -> grad f``, shape (nw, 1), with the unscaled ``p``.
    """

    sym: ca.SX | ca.MX
    grad: ca.Function

    def __post_init__(self) -> None:
        self._call = PinnedCall(self.grad, stats=False)
        self._last: tuple[bytes, bytes, float] | None = None

    def scale(self, w0: np.ndarray, p: np.ndarray) -> float:
        """IPOPT's gradient-based objective scale at the start point `w0` (nw,).

        The last start point's scale is kept: a re-solve from the same point and
        parameters evaluates no gradient.
        """
        key_w, key_p = w0.tobytes(), p.tobytes()
        last = self._last
        if last is not None and last[0] == key_w and last[1] == key_p:
            return last[2]
        with self._call.lock:
            self._call.load({self.grad.name_in(0): w0, self.grad.name_in(1): p})
            self._call.run()
            norm = float(np.max(np.abs(self._call.arrays_out[0]), initial=0.0))
        s = 1.0 if not np.isfinite(norm) or norm <= MAX_GRADIENT else max(MAX_GRADIENT / norm,
                                                                           MIN_SCALE)
        self._last = (key_w, key_p, s)
        return s


def objective_scaling(f: ca.SX | ca.MX, w: ca.SX | ca.MX, p: ca.SX | ca.MX,
                      solver: Solver) -> ObjectiveScaling | None:
    """The `ObjectiveScaling` of an NLP for `solver`, or None if it scales its own objective
    (`Solver.scale_objective` false).
    """
    if not solver.scale_objective:
        return None
    sym = type(w).sym("objective_scale")
    grad = ca.Function("objective_gradient", [w, p], [ca.gradient(f, w)], ["w", "p"], ["g"])
    return ObjectiveScaling(sym, grad)


class ScaledCall:
    """Call a solver of the scaled NLP as if it solved the unscaled one.

    Parameters
    ----------
    caller : BufferedCall
        The solver (its parameter vector ends with the scale).
    scaling : ObjectiveScaling
    """

    def __init__(self, caller: BufferedCall, scaling: ObjectiveScaling) -> None:
        self.caller, self.scaling, self.fn = caller, scaling, caller.fn

    def __call__(self, inputs: dict) -> tuple[dict, dict]:
        """Like `BufferedCall.__call__`; ``stats["objective_scale"]`` is the scale used."""
        p = np.asarray(inputs.get("p", np.zeros(0)), dtype=float).reshape(-1)
        s = self.scaling.scale(np.asarray(inputs["x0"], dtype=float).reshape(-1), p)
        scaled = dict(inputs)
        scaled["p"] = np.append(p, s)
        for key in ("lam_x0", "lam_g0"):
            if inputs.get(key) is not None:
                scaled[key] = s * np.asarray(inputs[key], dtype=float)
        res, stats = self.caller(scaled)
        for key in ("f", "lam_x", "lam_g"):
            if key in res:
                res[key] = res[key] / s
        if "lam_p" in res:
            res["lam_p"] = res["lam_p"][:-1] / s
        stats["objective_scale"] = s
        return res, stats


def wrap_call(caller: BufferedCall,
              scaling: ObjectiveScaling | None) -> "BufferedCall | ScaledCall":
    """`caller` itself, or a `ScaledCall` around it when the NLP's objective is scaled."""
    return caller if scaling is None else ScaledCall(caller, scaling)


def solver_problem(w, f, g, p, solver: Solver) -> tuple[dict, "ObjectiveScaling | None"]:
    """The problem ``{"x", "f", "g", "p"}`` that ``nlpsol`` gets for `solver`, and its scaling.

    With `Solver.nan_sentinel` (fatrop) the cost is NaN-safe (`ocpkit.ocp.solvers.sanitize`);
    with `Solver.scale_objective` it is scaled by a last parameter (`objective_scaling`);
    other solvers get the problem as it is. `NLPBuilder.finish` and the trajectory assembly
    (`ocpkit.ocp.phases.assembly`) both build their solvers from it.
    """
    problem = {"x": w, "f": f, "g": g, "p": p}
    if solver.nan_sentinel:  # a NaN cost at a trial point is rejected (see sanitize.py)
        problem = sanitized_problem(problem)
    scaling = objective_scaling(f, w, p, solver)
    if scaling is not None:  # the solver scales no objective: it solves ``s * f``
        problem = {**problem, "f": scaling.sym * problem["f"], "p": ca.vertcat(p, scaling.sym)}
    return problem, scaling
