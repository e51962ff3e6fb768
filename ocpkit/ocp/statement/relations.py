"""Turn user constraint expressions (`e >= c`, `e == c`, lists of them) into rows with bounds."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError

__all__ = ["Rows", "parse_relations", "stack_rows", "check_symbols"]


@dataclass
class Rows:
    """Constraint rows ``lb <= g <= ub``.

    Attributes
    ----------
    g : casadi.SX, shape (m, 1)
    lb, ub : ndarray, shape (m,)
    equality : ndarray of bool, shape (m,)
    """

    g: ca.SX
    lb: np.ndarray
    ub: np.ndarray
    equality: np.ndarray

    @property
    def size(self) -> int:
        """The number of rows."""
        return int(self.g.numel())


def _flatten(obj) -> list:
    if isinstance(obj, (list, tuple)):
        out = []
        for o in obj:
            out.extend(_flatten(o))
        return out
    return [obj]


def _const(e: ca.SX) -> float | None:
    if e.is_constant():
        return float(ca.DM(e))
    return None


def parse_relations(result, what: str) -> Rows:
    """Parse what a constraint function returned.

    Parameters
    ----------
    result : casadi.SX relation, or a list/tuple of them
        Relations built with ``<=``, ``>=`` or ``==`` (elementwise for vectors).
    what : str
        The argument's name, for error messages ("`path` constraint 0").

    Returns
    -------
    Rows
    """
    gs, lbs, ubs, eqs = [], [], [], []
    for item in _flatten(result):
        if isinstance(item, (bool, np.bool_)) or not isinstance(item, (ca.SX, ca.MX, ca.DM)):
            raise OCPDefinitionError(
                f"{what} must return a relation such as `expr >= 0` or `expr == 0` "
                f"(or a list of them), got {type(item).__name__} {item!r}"
            )
        if not isinstance(item, ca.SX):
            raise OCPDefinitionError(f"{what} must be built from the given symbols, got {item!r}")
        for i in range(item.numel()):
            e = item[i]
            if e.is_op(ca.OP_LE) or e.is_op(ca.OP_LT):
                lhs, rhs = e.dep(0), e.dep(1)  # lhs <= rhs
                cl, cr = _const(lhs), _const(rhs)
                if cl is not None and cr is None:
                    gs.append(rhs)
                    lbs.append(cl)
                    ubs.append(np.inf)
                elif cr is not None and cl is None:
                    gs.append(lhs)
                    lbs.append(-np.inf)
                    ubs.append(cr)
                else:
                    gs.append(lhs - rhs)
                    lbs.append(-np.inf)
                    ubs.append(0.0)
                eqs.append(False)
            elif e.is_op(ca.OP_EQ):
                lhs, rhs = e.dep(0), e.dep(1)
                cl, cr = _const(lhs), _const(rhs)
                if cl is not None and cr is None:
                    gs.append(rhs)
                    lbs.append(cl)
                    ubs.append(cl)
                elif cr is not None and cl is None:
                    gs.append(lhs)
                    lbs.append(cr)
                    ubs.append(cr)
                else:
                    gs.append(lhs - rhs)
                    lbs.append(0.0)
                    ubs.append(0.0)
                eqs.append(True)
            else:
                raise OCPDefinitionError(
                    f"{what} must return a relation such as `expr >= 0` or `expr == 0`, "
                    f"got the expression {e}"
                )
    if not gs:
        return Rows(ca.SX(0, 1), np.zeros(0), np.zeros(0), np.zeros(0, bool))
    lb, ub = np.array(lbs, float), np.array(ubs, float)
    nan = np.nonzero(np.isnan(lb) | np.isnan(ub))[0]
    if nan.size:
        raise OCPDefinitionError(f"{what} row {int(nan[0])} compares with NaN")
    never = np.nonzero((lb == np.inf) | (ub == -np.inf))[0]
    if never.size:
        raise OCPDefinitionError(
            f"{what} row {int(never[0])} asks an expression to equal or exceed an infinite "
            f"bound ({lb[never[0]]}, {ub[never[0]]}), which no value meets"
        )
    bad = np.nonzero(lb > ub)[0]
    if bad.size:
        raise OCPDefinitionError(f"{what} row {int(bad[0])} can never hold (lower > upper)")
    return Rows(ca.vertcat(*gs), lb, ub, np.array(eqs, bool))


def stack_rows(rows_list: list[Rows]) -> tuple:
    """Concatenate several `Rows`: ``(g or None, lb, ub, equality)``."""
    if not rows_list:
        return None, np.zeros(0), np.zeros(0), np.zeros(0, bool)
    return (ca.vertcat(*[r.g for r in rows_list]), np.concatenate([r.lb for r in rows_list]),
            np.concatenate([r.ub for r in rows_list]),
            np.concatenate([r.equality for r in rows_list]))


def check_symbols(what: str, expr: ca.SX | None, allowed: list) -> None:
    """Raise `OCPDefinitionError` if `expr` uses a symbol outside `allowed`."""
    if expr is None:
        return
    free = [s for s in ca.symvar(expr) if not any(ca.depends_on(s, a) for a in allowed)]
    if free:
        raise OCPDefinitionError(
            f"the {what} uses symbols that are not this OCP's states, controls or "
            f"parameters: {[str(s) for s in free]} (declare them with `ocp.parameter`)"
        )
