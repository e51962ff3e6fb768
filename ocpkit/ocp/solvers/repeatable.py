"""sqpmethod with qpOASES (or OSQP), repeatable: a fresh solver instance for every solve.

qpOASES keeps its working set and factorizations in the solver's call memory and hot-starts
every QP from the previous one, across solves too: the first QP of a solve starts from the
last QP of the solve before, so identical calls gave 167, 165 and 166 SQP iterations (P1,
N = 50) and results that differ by about 1e-9. CasADi can neither reset nor free a call
memory (a released one is handed out again as it was), and its qpOASES interface has no
option to start cold. So `OCP.solve` calls sqpmethod with qpOASES through a new instance
each time (`fresh_instance`, when `Solver.fresh_instance_when` says so), built from the same
source with the derivative functions the first instance made (0.9 ms at N = 8, 1.6 ms at
N = 20); every call then gives the first call's result, to the last bit. With the cold start
of qpOASES that this means, a P1 solve takes 19 % longer at N = 8 (16 ms against 13.4 ms)
and 5 % at N = 20 (229 ms against 217 ms; ``benchmarks/repeatable.py``). OSQP keeps its
workspace the same way (100, 101, 101 iterations at N = 8) and gets a fresh instance too;
IPOPT, fatrop and qrqp repeat themselves as they are. The MPC controller keeps its instances
on purpose: there each QP hot-starts from the previous control step.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from .base import Solver, derivative_options
from .quiet import build_nlpsol

__all__ = ["needs_fresh_instance", "fresh_instance"]


def _solver(solver: Solver | str) -> Solver:
    if isinstance(solver, Solver):
        return solver
    from .registry import solver_preset

    return solver_preset(solver)


def needs_fresh_instance(solver: Solver | str, options: dict[str, Any]) -> bool:
    """Whether a solver built with `options` keeps state between calls.

    Parameters
    ----------
    solver : Solver or str
        The solver, or a registered name (``"sqpmethod"``, ``"ipopt"``, ...).
    options : dict
        The options it was built with (``qpsol`` among them for sqpmethod).
    """
    return _solver(solver).needs_fresh_instance(options)


def fresh_instance(solver: ca.Function, source: Any, options: dict[str, Any],
                   spec: Solver | str = "sqpmethod") -> ca.Function:
    """A new instance of `solver` (same name, same source, same options).

    Parameters
    ----------
    solver : casadi.Function
        The ``nlpsol`` instance built from `source` with `options`.
    source : dict or casadi.Function
        The NLP ``{"x", "f", "g", "p"}`` or the compiled library it was built from.
    options : dict
        Its ``nlpsol`` options.
    spec : Solver or str, optional
        Its `Solver` (or registered name): the plugin, and the derivative functions the new
        instance takes from `solver` (`Solver.fresh_derivatives`).

    Returns
    -------
    casadi.Function
        A solver with no call memory yet: its first call starts qpOASES cold.
    """
    spec = _solver(spec)
    extra = derivative_options(solver, {k: v for k, v in spec.fresh_derivatives.items()
                                        if v not in options})
    return build_nlpsol(solver.name(), spec, source, {**options, **extra})
