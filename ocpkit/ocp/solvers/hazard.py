"""Whether a NaN or inf can appear in an NLP's constraints or derivatives at finite variables.

fatrop can spin forever (ignoring ``max_iter`` and signals, calling no callback) once a NaN
or inf appears: a derivative (first or second order) that is not finite at an iterate whose
values are, and also constraint values that are NaN at its trial points (``log(1.3 - pos)``
in the dynamics, multiple shooting with RK4: it evaluates ``g`` at NaN points without end).
The cost is made NaN-safe (`ocpkit.ocp.solvers.sanitize`); sanitizing every constraint row
and derivative was measured too expensive (20 to 45 % of the solve time). So a solve runs
under the watchdog (`ocpkit.ocp.solvers.watchdog`, a fork per solve) only when a NaN or inf
can appear at all, and `nan_hazard` finds out from the expression graph, once per built NLP,
by a pass over its instructions that tracks for each value whether it

- depends on the variables (a parameter-only value has structural zero derivatives),
- can be NaN or inf at finite variables (``1/x``, ``log x``, ``sqrt x``, ``exp`` overflowing),
- can have a NaN or inf derivative where it is finite.

The NLP is clear when no constraint can be NaN or inf and no derivative of the cost or the
constraints can be where their values are finite. The operations that can make a derivative
so: ``sqrt``, ``asin``, ``acos``, ``acosh``, ``atan2``, ``hypot``, a non-integer power below
2 (``x**1.5``: its second derivative at 0), a pole (``log x``, ``1/x``, ``x**-2``: at
``x = 1e-200`` the value is finite, the second derivative overflows), a power with a varying
exponent, a call of
another function (an interpolant, an integrator: not looked into), and an operation that
turns a NaN or inf into a finite value (``1/(1 + exp(-x))`` at ``x = -1000``: ``tanh``,
``atan``, ``erf``, ``exp``, ``fmin``/``fmax``, a division by it), whose
derivative then carries it (``0 * inf``). Sums, products, ``sin``, ``cos``, ``exp``, integer
powers and divisions by parameters keep every value and derivative finite: P1 and P3 are clear,
and their fatrop solves run in the process, with no fork. Assumed: no product of finite
values overflows (iterates below about 1e150 in magnitude).

The answer errs on the safe side: an NLP it flags may never meet such a point (its solves
then pay the watchdog's fork), one it clears cannot.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

__all__ = ["nan_hazard", "nan_hazards"]

_O = ca
#: Finite where the inputs are finite, non-finite where one is, finite derivatives where
#: finite (overflow aside).
_TOTAL = frozenset({_O.OP_ASSIGN, _O.OP_ADD, _O.OP_SUB, _O.OP_MUL, _O.OP_NEG, _O.OP_SQ,
                    _O.OP_TWICE, _O.OP_SIN, _O.OP_COS, _O.OP_FABS, _O.OP_ASINH,
                    # ``c ? x : 0``: CasADi differentiates it into ``c ? dx : 0``, so a NaN
                    # or inf in the branch not taken stays out of the derivative too
                    _O.OP_IF_ELSE_ZERO})
#: Can be non-finite at finite inputs; finite derivatives where finite.
_CREATING = frozenset({_O.OP_DIV, _O.OP_INV, _O.OP_LOG, _O.OP_TAN, _O.OP_ATANH, _O.OP_LOG1P,
                       _O.OP_ERFINV, _O.OP_FMOD, _O.OP_REMAINDER, _O.OP_EXP, _O.OP_SINH,
                       _O.OP_COSH, _O.OP_EXPM1})
#: Can map a non-finite input to a finite value (the derivative then carries it).
_SATURATING = frozenset({_O.OP_DIV, _O.OP_INV, _O.OP_EXP, _O.OP_EXPM1, _O.OP_ATAN,
                         _O.OP_TANH, _O.OP_ERF, _O.OP_FMIN, _O.OP_FMAX, _O.OP_COPYSIGN, _O.OP_FMOD,
                         _O.OP_REMAINDER})
#: Finite value, possibly a non-finite first or second derivative.
_SINGULAR = {_O.OP_SQRT: "sqrt", _O.OP_ASIN: "asin", _O.OP_ACOS: "acos",
             _O.OP_ACOSH: "acosh", _O.OP_ATAN2: "atan2", _O.OP_HYPOT: "hypot"}
#: A pole at 0: at an argument of 1e-200 the value is finite, its second derivative is not.
_POLE = {_O.OP_DIV: "div", _O.OP_INV: "inv", _O.OP_LOG: "log"}
#: Comparisons: a finite value (0 or 1) whatever the inputs.
_LOGICAL = frozenset({_O.OP_LT, _O.OP_LE, _O.OP_EQ, _O.OP_NE, _O.OP_NOT, _O.OP_AND, _O.OP_OR})
#: Values whose derivative is structurally zero (CasADi simplifies ``0 * d`` away).
_ZERO_DERIVATIVE = _LOGICAL | {_O.OP_FLOOR, _O.OP_CEIL, _O.OP_SIGN}
#: The inputs through which a saturating operation can turn a non-finite value finite
#: (default: all).
_SATURATING_IN = {_O.OP_DIV: (1,), _O.OP_FMOD: (1,), _O.OP_REMAINDER: (1,),
                  _O.OP_COPYSIGN: (1,)}


def _power(exponent: float | None) -> tuple[bool, str | None]:
    """``(creating, singular reason)`` of ``x**exponent`` (None: not a known constant)."""
    if exponent is None or not math.isfinite(exponent):
        return True, "a power with a varying exponent"
    if float(exponent).is_integer():
        if exponent < 0:  # a pole at 0, as 1/x
            return True, f"x**{exponent:g} (its derivatives overflow near 0)"
        return False, None  # a polynomial
    if exponent < 2:
        return True, f"x**{exponent:g} (its derivatives at 0)"
    return True, None  # NaN below 0, finite derivatives to second order at 0


def nan_hazard(w: Any, p: Any, f: Any, g: Any) -> str | None:
    """Why the NLP ``min f(w, p) s.t. g(w, p)`` can have a NaN or inf derivative where its
    values are finite, or None when it cannot (see the module).

    Parameters
    ----------
    w : casadi.SX, shape (nw, 1)
        The variables.
    p : casadi.SX, shape (np, 1)
        The parameters (finite values).
    f : casadi.SX, shape (1, 1)
        The cost.
    g : casadi.SX, shape (ng, 1)
        The constraints.

    Returns
    -------
    str or None
        The first operation found that makes it possible ("sqrt", "a call of ..."), or None.
        Expressions that are not ``SX`` are not looked into: "not an SX graph".
    """
    return nan_hazards(w, p, f, g)[0]


def nan_hazards(w: Any, p: Any, f: Any, g: Any) -> tuple[str | None, str | None]:
    """``(nan_hazard, cost)``: `nan_hazard`'s answer and, from the same pass, why the cost's
    value can be NaN or inf at finite variables (``"exp in the cost"``), or None.

    The cost's reason is only looked for while `nan_hazard` finds nothing: when the first
    entry is not None, the second is None whatever the cost.
    """
    if not all(isinstance(e, ca.SX) for e in (w, p, f, g)):
        return "not an SX graph", None
    fun = ca.Function("hazard", [w, p], [f, g], {"allow_free": True})
    ops = [fun.instruction_id(k) for k in range(fun.n_instructions())]
    if _clear_by_operations(fun, ops):
        return None, None
    return _value_pass(fun, ops)


def _value_pass(fun: ca.Function, ops: list[int]) -> tuple[str | None, str | None]:
    """`nan_hazards` of `fun` (outputs: the cost, then the constraints) by the pass over its
    instructions `ops`, tracking each value (see the module).
    """
    cost: str | None = None
    size = fun.sz_w()
    varies = [False] * size
    nonfinite: list[str | None] = [None] * size  # what can make the value NaN or inf
    hazard: list[str | None] = [None] * size  # what can make a derivative NaN or inf
    const: list[float | None] = [None] * size
    op_in, op_out = fun.instruction_input, fun.instruction_output
    for k, op in enumerate(ops):
        if op in _TOTAL:  # the common case, as `_step` has it: inherited, nothing new
            ins = op_in(k)
            moving = any(varies[i] for i in ins)
            bad = next((nonfinite[i] for i in ins if nonfinite[i] is not None), None)
            inherited = None if not moving else next(
                (hazard[i] for i in ins if hazard[i] is not None), None)
            for o in op_out(k):
                varies[o], nonfinite[o], hazard[o], const[o] = moving, bad, inherited, None
            continue
        if op == ca.OP_OUTPUT:
            (i,) = op_in(k)
            if hazard[i] is not None:
                return hazard[i], None
            if varies[i] and nonfinite[i] is not None:
                if op_out(k)[0] == 1:
                    return f"{nonfinite[i]} in a constraint", None
                cost = cost or f"{nonfinite[i]} in the cost"  # made NaN-safe for fatrop
            continue
        if op == ca.OP_INPUT:
            (o,) = op_out(k)
            varies[o], nonfinite[o], hazard[o] = op_in(k)[0] == 0, None, None
            const[o] = None
            continue
        if op == ca.OP_CONST:
            (o,) = op_out(k)
            value = float(fun.instruction_constant(k))
            varies[o], hazard[o], const[o] = False, None, value
            nonfinite[o] = None if math.isfinite(value) else f"the constant {value}"
            continue
        state = _step(op, op_in(k), varies, nonfinite, hazard, const)
        for o in op_out(k):
            varies[o], nonfinite[o], hazard[o] = state
            const[o] = None
    return None, cost


#: Operations that can make no value or derivative NaN or inf (with finite constants):
#: a graph of these only is clear without following its values.
_HARMLESS = _TOTAL | _ZERO_DERIVATIVE | {_O.OP_INPUT, _O.OP_OUTPUT, _O.OP_CONST}


def _clear_by_operations(fun: ca.Function, ops: list[int]) -> bool:
    """Whether `fun`'s instructions `ops` are all `_HARMLESS` and its constants finite:
    then `nan_hazard` is None (nothing can create a NaN or inf, nor a singular
    derivative), found without the pass over the values. False: the pass decides.
    """
    if not _HARMLESS.issuperset(ops):
        return False
    return all(math.isfinite(float(fun.instruction_constant(k)))
               for k, op in enumerate(ops) if op == ca.OP_CONST)


def _step(op: int, ins: list[int], varies: list[bool], nonfinite: list[str | None],
          hazard: list[str | None], const: list[float | None]
          ) -> tuple[bool, str | None, str | None]:
    """``(varies, what can make it non-finite, hazard)`` of one instruction's result."""
    bad = next((nonfinite[i] for i in ins if nonfinite[i] is not None), None)
    if op in _ZERO_DERIVATIVE:  # structural zero derivative: only the value matters
        return False, None if op in _LOGICAL else bad, None
    if not any(varies[i] for i in ins):  # parameters and constants only: zero derivative
        return False, bad, None
    inherited = next((hazard[i] for i in ins if hazard[i] is not None), None)
    if op in _SINGULAR:
        return True, bad or _SINGULAR[op], inherited or _SINGULAR[op]
    if op in _POLE and (op != ca.OP_DIV or varies[ins[1]]):
        why = f"{_POLE[op]} (its derivatives overflow near 0, where its value is finite)"
        return True, bad or _POLE[op], inherited or why
    if op in (ca.OP_POW, ca.OP_CONSTPOW):
        expo = ins[1]
        creating, singular = _power(None if varies[expo] else const[expo])
        return True, bad or ("a power" if creating else None), inherited or singular
    if op not in _TOTAL and op not in _CREATING and op not in _SATURATING:
        why = f"operation {_op_name(op)} (not looked into)"
        return True, bad or why, inherited or why
    creating = op in _CREATING and not (op == ca.OP_DIV and not varies[ins[1]])
    sat = _SATURATING_IN.get(op, range(len(ins))) if op in _SATURATING else ()
    source = next((nonfinite[ins[j]] for j in sat
                   if varies[ins[j]] and nonfinite[ins[j]] is not None), None)
    if source is not None:
        return True, source, inherited or (
            f"{_op_name(op)} of a value that can be NaN or inf ({source}): its derivative "
            "carries it")
    return True, bad or (_op_name(op) if creating else None), inherited


def _op_name(op: int) -> str:
    """CasADi's name of operation `op` (``OP_SQRT`` -> "sqrt")."""
    for name in dir(ca):
        if name.startswith("OP_") and getattr(ca, name) == op:
            return name[3:].lower()
    return str(op)
