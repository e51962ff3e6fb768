"""Evaluate an SX `casadi.Function` on many points at once, for ensemble rollouts.

CasADi's own batch evaluation (``Function.map``) spends most of its time converting numpy
arrays to and from ``DM`` (about 0.2 ms for a 3 x 1000 array). For rollouts of many
trajectories we instead translate the function's instruction list, once, into a numpy
function that evaluates every instruction on whole arrays (one ufunc call per
instruction). Functions with an instruction we cannot translate fall back to
``Function.map``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np
from numpy.typing import NDArray

__all__ = ["BatchFunction", "batch_function"]

_UNARY = {
    "OP_ASSIGN": "{0}",
    "OP_NEG": "-{0}",
    "OP_EXP": "np.exp({0})",
    "OP_LOG": "np.log({0})",
    "OP_SQRT": "np.sqrt({0})",
    "OP_SQ": "{0} * {0}",
    "OP_TWICE": "2.0 * {0}",
    "OP_INV": "1.0 / {0}",
    "OP_SIN": "np.sin({0})",
    "OP_COS": "np.cos({0})",
    "OP_TAN": "np.tan({0})",
    "OP_ASIN": "np.arcsin({0})",
    "OP_ACOS": "np.arccos({0})",
    "OP_ATAN": "np.arctan({0})",
    "OP_SINH": "np.sinh({0})",
    "OP_COSH": "np.cosh({0})",
    "OP_TANH": "np.tanh({0})",
    "OP_ASINH": "np.arcsinh({0})",
    "OP_ACOSH": "np.arccosh({0})",
    "OP_ATANH": "np.arctanh({0})",
    "OP_FABS": "np.abs({0})",
    "OP_SIGN": "np.sign({0})",
    "OP_FLOOR": "np.floor({0})",
    "OP_CEIL": "np.ceil({0})",
    "OP_NOT": "np.logical_not({0}) * 1.0",
    "OP_LOG1P": "np.log1p({0})",
    "OP_EXPM1": "np.expm1({0})",
}
_BINARY = {
    "OP_ADD": "{0} + {1}",
    "OP_SUB": "{0} - {1}",
    "OP_MUL": "{0} * {1}",
    "OP_DIV": "{0} / {1}",
    "OP_POW": "np.power({0}, {1})",
    "OP_CONSTPOW": "np.power({0}, {1})",
    "OP_ATAN2": "np.arctan2({0}, {1})",
    "OP_FMIN": "np.minimum({0}, {1})",
    "OP_FMAX": "np.maximum({0}, {1})",
    "OP_FMOD": "np.fmod({0}, {1})",
    "OP_COPYSIGN": "np.copysign({0}, {1})",
    "OP_HYPOT": "np.hypot({0}, {1})",
    "OP_LT": "({0} < {1}) * 1.0",
    "OP_LE": "({0} <= {1}) * 1.0",
    "OP_EQ": "({0} == {1}) * 1.0",
    "OP_NE": "({0} != {1}) * 1.0",
    "OP_AND": "np.logical_and({0}, {1}) * 1.0",
    "OP_OR": "np.logical_or({0}, {1}) * 1.0",
    "OP_IF_ELSE_ZERO": "np.where({0} != 0, {1}, 0.0)",
}


def _opcode_names() -> dict[int, str]:
    return {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}


def _translate(fun: ca.Function) -> tuple[str, tuple[float, ...]] | None:
    """Python source of a numpy version of `fun` and its constants; None if untranslatable."""
    names = _opcode_names()
    lines = ["def _batch(args, consts, n):", "    outs = [[0.0] * k for k in n]"]
    consts_used: list[float] = []
    for k in range(fun.n_instructions()):
        op = names.get(fun.instruction_id(k), "?")
        ins = fun.instruction_input(k)
        outs = fun.instruction_output(k)
        if op == "OP_INPUT":
            lines.append(f"    w{outs[0]} = args[{ins[0]}][{ins[1]}]")
        elif op == "OP_OUTPUT":
            lines.append(f"    outs[{outs[0]}][{outs[1]}] = w{ins[0]}")
        elif op == "OP_CONST":
            consts_used.append(float(fun.instruction_constant(k)))
            lines.append(f"    w{outs[0]} = consts[{len(consts_used) - 1}]")
        elif op in _UNARY:
            lines.append(f"    w{outs[0]} = " + _UNARY[op].format(f"w{ins[0]}"))
        elif op in _BINARY:
            lines.append(
                f"    w{outs[0]} = " + _BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}")
            )
        else:
            return None
    lines.append("    return outs")
    return "\n".join(lines), tuple(consts_used)


class BatchFunction:
    """An SX function evaluated on a batch of points, one ufunc per instruction.

    Parameters
    ----------
    fun : casadi.Function
        An SX function whose inputs and outputs are column vectors.
    batched : sequence of bool
        For each input, whether it comes per point (shape (n_i, R)) or shared (shape (n_i,)).

    Notes
    -----
    Call with one array per input: shape (n_i, R) where `batched`, (n_i,) otherwise. Returns
    a list with one (m_j, R) array per output. ``backend`` is ``"numpy"`` when the
    function translated, ``"casadi"`` when it fell back to ``Function.map``.
    """

    def __init__(self, fun: ca.Function, batched: Sequence[bool]) -> None:
        self.fun = fun
        self.batched = tuple(bool(b) for b in batched)
        self._out_rows = [
            np.asarray(fun.sparsity_out(j).row(), dtype=int) for j in range(fun.n_out())
        ]
        self._out_n = [fun.size1_out(j) for j in range(fun.n_out())]
        translated = _translate(fun) if fun.is_a("SXFunction") else None
        self._maps: dict[int, ca.Function] = {}
        if translated is None:
            self.backend = "casadi"
            self._numpy: Callable | None = None
        else:
            source, self._consts = translated
            namespace: dict = {"np": np}
            # The source holds only integer indices and names from the tables above.
            exec(compile(source, f"<batch {fun.name()}>", "exec"), namespace)  # noqa: S102
            self._numpy = namespace["_batch"]
            self.backend = "numpy"

    def __call__(self, *args: NDArray[np.float64] | float) -> list[NDArray[np.float64]]:
        """Evaluate on R points: batched inputs of shape (n_i, R), shared ones (n_i,).

        Returns one array of shape (m_j, R) per output (point-minor: row ``i`` holds
        entry ``i`` of every point, so rows are contiguous).
        """
        R = next(np.shape(a)[1] for a, b in zip(args, self.batched) if b)
        if self._numpy is not None:
            cols = [a if b else np.atleast_1d(a) for a, b in zip(args, self.batched)]
            raw = self._numpy(cols, self._consts, [len(r) for r in self._out_rows])
            result = []
            for rows, n, vals in zip(self._out_rows, self._out_n, raw):
                out = np.zeros((n, R)) if len(rows) < n else np.empty((n, R))
                for i, v in zip(rows, vals):
                    out[i] = v
                result.append(out)
            return result
        fmap = self._maps.get(R)
        if fmap is None:
            fmap = self._maps[R] = self.fun.map(R)
        res = fmap(*args)
        res = res if isinstance(res, (list, tuple)) else [res]
        return [np.asarray(r, dtype=float).reshape(-1, R) for r in res]


def batch_function(fun: ca.Function, batched: Sequence[bool]) -> BatchFunction:
    """Wrap `fun` for batch evaluation; see `BatchFunction`."""
    return BatchFunction(fun, batched)
