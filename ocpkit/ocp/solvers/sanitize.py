"""fatrop's cost with NaN values replaced by a huge sentinel, so that its line search
rejects a trial point where the cost is not finite.

fatrop takes a trial point whose cost is NaN (a NaN compares false, so the step is not
rejected); at that point the Hessian is NaN, and its inertia correction
(``IpSearchDirImpl::compute_search_dir``) then increases the regularization forever: the
process spins at 100 % CPU, ignoring ``max_iter`` and signals. CasADi's fatrop interface
calls no iteration callback that could stop it. So for fatrop every term of the cost is
built as ``if_else(|e| < inf, e, SENTINEL)``: equal to ``e`` wherever ``e`` is finite
(same values, same derivatives), and a huge finite value where it is not, which the line
search rejects like any bad step. Term by term, because a stage's cost depends on that
stage alone: one condition on the whole sum would couple every stage in the Hessian.
`restore_nonfinite` turns the sentinel back into NaN in what the solver returns, so the
diagnostics name it; the start-point guard treats it as NaN too. P1 (N = 50): about 4 %
more solve time (``benchmarks/unicycle.py``).

NaN in the constraints (the dynamics) mid-solve: fatrop's backtracking line search rejects a
trial point whose constraints cannot be evaluated, but its soft restoration step
(``IpLinesearch::try_soft_resto_step``) does not check, accepted such a point and then
spun in the inertia correction. ocpkit turns that step off by default
(``soft_rest_pd_error_reduction_factor = 0``, `ocpkit.ocp.solvers.fatrop`; fatrop then goes
straight to its regular restoration phase; P1 at N = 50 and 200, P3 at N = 50: same
iterations and optimum, solve time within 2 %, ``benchmarks/fatrop_soft_resto.py``), and
such a solve now ends with ``success=False`` in well under a second.
Sanitizing the constraint rows instead was measured too expensive: every row made P1's
fatrop solve 20 to 45 % slower and its build 3 times longer, ``F`` in the gap rows alone
10 to 19 %.

Not covered here: NaN or inf in the derivatives only (finite values): at a point where,
say, ``sqrt(0)`` is evaluated, the Jacobian is infinite and fatrop's inertia correction has
no bound; nor NaN constraint values that fatrop keeps evaluating without end
(``log(1.3 - pos)`` in RK4 dynamics). Such a solve is stopped by the watchdog
(`ocpkit.ocp.solvers.watchdog`) and ends in a named failure (``Watchdog_Timeout``); an NLP
where neither can happen (`ocpkit.ocp.solvers.hazard`) is solved without it.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["SENTINEL", "sanitized_problem", "restore_nonfinite", "all_finite"]

#: The value a NaN or inf cost or constraint takes in fatrop's NLP (IPOPT and fatrop treat
#: bounds beyond 1e19 as infinite, so no real value comes near it).
SENTINEL = 1e20


def _finite_or_sentinel(expr: Any) -> Any:
    n = int(expr.numel())
    if n == 0:
        return expr
    return ca.if_else(ca.fabs(expr) < ca.inf, expr, SENTINEL)  # entry by entry


def _summands(expr: Any, limit: int = 100000) -> list:
    """The terms of a sum ``a + b + ...`` (an SX scalar), or ``[expr]``."""
    if not isinstance(expr, ca.SX) or expr.numel() != 1:
        return [expr]
    out: list = []
    stack = [expr]
    while stack:
        e = stack.pop()
        if e.is_op(ca.OP_ADD) and len(out) + len(stack) < limit:
            stack.extend((e.dep(1), e.dep(0)))
        else:
            out.append(e)
    return out[::-1]


def sanitized_problem(problem: dict) -> dict:
    """``{"x", "f", "g", "p"}`` with every term of the cost ``f`` finite (see the module)."""
    terms = _summands(problem["f"])
    if len(terms) > 1:  # SX scalars: one vector operation instead of one per term, and
        # their sum in one call, in order: the same graph as term by term (tested)
        return {**problem, "f": ca.sum1(_finite_or_sentinel(ca.vertcat(*terms)))}
    return {**problem, "f": _finite_or_sentinel(terms[0])}


#: Values at or beyond this are the sentinel (0.5: a sentinel scaled and unscaled again).
_SENTINEL_FROM = 0.5 * SENTINEL


def restore_nonfinite(values: np.ndarray) -> np.ndarray:
    """`values` with the sentinel (and anything beyond it) turned back into NaN (a copy)."""
    out = np.array(values, dtype=float, copy=True)
    out[np.abs(out) >= _SENTINEL_FROM] = np.nan
    return out


def all_finite(values: np.ndarray) -> bool:
    """Whether every entry of `values` is finite once the sentinel counts as NaN (what
    `restore_nonfinite` would leave finite), without the copy.
    """
    return bool(np.all(np.abs(values) < _SENTINEL_FROM))
