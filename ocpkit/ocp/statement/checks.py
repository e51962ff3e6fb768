"""Checks of an `OCP`'s statement made when a term is given, so that a bad one fails there
(naming the argument) and not later inside CasADi or the solver.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import DimensionError, OCPDefinitionError
from .relations import check_symbols

__all__ = ["check_cost_term", "parameter_value"]


def check_cost_term(expr: ca.SX, what: str, args: tuple, p: ca.SX) -> None:
    """Raise `OCPDefinitionError` if the scalar cost term `expr` is a relation, a NaN or
    inf constant, or uses symbols outside `args` (the `Named` views, or SX) and `p`.
    """
    if any(expr.is_op(op) for op in (ca.OP_LE, ca.OP_LT, ca.OP_EQ, ca.OP_NE)):
        raise OCPDefinitionError(f"`{what}` must return a cost, got the relation {expr}")
    if expr.is_constant():
        value = float(ca.DM(expr))
        if not np.isfinite(value):
            raise OCPDefinitionError(f"`{what}` must be finite, got the constant {value}")
    elif _has_nonfinite_constant(expr):
        raise OCPDefinitionError(f"`{what}` contains a NaN or inf constant: {expr}")
    symbols = [getattr(a, "vector", a) for a in args] + [p]
    check_symbols(f"`{what}` cost", expr, [s for s in symbols if isinstance(s, ca.SX)])


def _has_nonfinite_constant(expr: ca.SX) -> bool:
    """Whether the SX graph of `expr` holds a NaN or inf constant (``inf * u``, say)."""
    stack, seen = [expr], 0
    while stack and seen < 2000:  # a bounded walk (the start-point guard catches the rest)
        e = stack.pop()
        seen += 1
        if e.is_constant():
            if not np.isfinite(float(ca.DM(e))):
                return True
            continue
        if e.is_symbolic() or e.n_dep() == 0:
            continue
        stack.extend(e.dep(i) for i in range(e.n_dep()))
    return False


def parameter_value(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """The value of parameter `name`: a finite scalar or vector, shape (n,) with n >= 1."""
    if value is None or isinstance(value, (str, bytes, bool, np.bool_)):
        raise OCPDefinitionError(
            f"`value` of parameter {name!r} must be a number or a vector, got {value!r}"
        )
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise OCPDefinitionError(
            f"`value` of parameter {name!r} must be a number or a vector, got {value!r}"
        ) from None
    if arr.ndim > 1 and sum(d > 1 for d in arr.shape) > 1:
        raise DimensionError(
            f"`value` of parameter {name!r} must be a scalar or a vector, got shape "
            f"{arr.shape} (declare one parameter per matrix column, or flatten it yourself)"
        )
    arr = arr.reshape(-1)
    if arr.size == 0:
        raise DimensionError(f"`value` of parameter {name!r} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"`value` of parameter {name!r} must be finite, got {arr.tolist()}")
    return arr
