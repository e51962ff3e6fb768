"""Calling a CasADi function with numpy arrays, without converting them.

A plain call ``solver(x0=..., lbx=..., ...)`` turns every numpy input into a ``casadi.DM``
and every output back, element by element: about 0.13 microseconds per number, so 0.4 ms
per solve of P1 at N = 50 (8 inputs and 6 outputs of a few hundred numbers) and tens of
milliseconds at N = 3200. `BufferedCall` instead hands CasADi pointers to the numpy arrays
(``Function.buffer``): the inputs are read and the outputs written in place, and a call
costs about 10 microseconds on top of the solver itself.

One buffer serves one call at a time: calls from several threads are serialized by a lock.
(Concurrent calls of one IPOPT solver crash the process even through CasADi's plain call, so
this only makes that case safe; it does not make it parallel.)
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["BufferedCall", "PinnedCall", "read_stats", "UNREADABLE_STATUS"]


#: The status of a call whose statistics CasADi cannot read (`read_stats`).
UNREADABLE_STATUS = "Stopped_Without_Status"


def read_stats(buffer: Any) -> dict:
    """``buffer.stats()``, or ``{"return_status": UNREADABLE_STATUS, "success": False}`` for
    statistics CasADi cannot read: sqpmethod that stops inside an iteration (its eigenvalue
    convexification failed, an evaluation failed) leaves its return status unset, and reading
    it raises. The call's outputs stand; the failure is data.
    """
    try:
        return buffer.stats()
    except RuntimeError:
        return {"return_status": UNREADABLE_STATUS, "success": False}


class BufferedCall:
    """A CasADi function called through a buffer of numpy arrays.

    Parameters
    ----------
    fn : casadi.Function
        Any function with dense vector inputs and outputs (an ``nlpsol`` here).

    Examples
    --------
    >>> import casadi as ca, numpy as np
    >>> x = ca.SX.sym("x", 3)
    >>> call = BufferedCall(ca.Function("f", [x], [2 * x], ["x"], ["y"]))
    >>> out, _ = call({"x": np.arange(3.0)})
    >>> out["y"]
    array([0., 2., 4.])
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self.names_in = tuple(fn.name_in())
        self.names_out = tuple(fn.name_out())
        self.sizes_in = tuple(int(fn.nnz_in(i)) for i in range(fn.n_in()))
        self.sizes_out = tuple(int(fn.nnz_out(i)) for i in range(fn.n_out()))
        self._zeros = tuple(np.zeros(n) for n in self.sizes_in)
        self._lock = threading.Lock()
        # casadi's FunctionBuffer and its evaluation, made on the first call
        self._buffer: Any = None
        self._eval: Any = None

    def _arrays(self, inputs: Mapping[str, np.ndarray]) -> list[np.ndarray]:
        unknown = set(inputs) - set(self.names_in)
        if unknown:
            raise ValueError(
                f"unknown inputs {sorted(unknown)} for {self.fn.name()!r} "
                f"(expected some of {list(self.names_in)})"
            )
        args = []
        for name, n, zero in zip(self.names_in, self.sizes_in, self._zeros):
            value = inputs.get(name)
            if value is None:
                args.append(zero)
                continue
            a = np.ascontiguousarray(value, dtype=float).reshape(-1)
            if a.size != n:
                raise ValueError(f"input {name!r} of {self.fn.name()!r} has {a.size} values, "
                                 f"expected {n}")
            args.append(a)
        return args

    def __call__(self, inputs: Mapping[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict]:
        """Evaluate once.

        Parameters
        ----------
        inputs : mapping of str to array_like
            Values by input name; a missing input is zero.

        Returns
        -------
        outputs : dict of str to ndarray
            Fresh 1-D arrays, one per output (``(nnz,)``, column-major for matrices).
        stats : dict
            ``fn.stats()`` of this call.

        Raises
        ------
        RuntimeError
            Whatever CasADi raises (an option the solver rejects at solve time, say).
        """
        args = self._arrays(inputs)
        outs = [np.empty(n) for n in self.sizes_out]
        with self._lock:
            if self._buffer is None:
                self._buffer, self._eval = self.fn.buffer()
            buf = self._buffer
            for i, a in enumerate(args):
                buf.set_arg(i, a.data)
            for i, o in enumerate(outs):
                buf.set_res(i, o.data)
            self._eval()
            stats = read_stats(buf)
        return dict(zip(self.names_out, outs)), stats


class PinnedCall(BufferedCall):
    """A `BufferedCall` whose buffer is bound once to arrays it owns: a call copies the
    inputs into them and the outputs out of them, with no binding per call.

    For a function called many times in a loop (an MPC re-plan): on the P3 MPC's solver
    (8 inputs, 6 outputs) a call costs about 15 microseconds less than `BufferedCall`'s.
    Same interface and results; inputs may be any array_like of the right size.

    Parameters
    ----------
    fn : casadi.Function
    stats : bool
        Return ``fn``'s statistics (False for a function that keeps none, an external one).

    Attributes
    ----------
    arrays_in, arrays_out : tuple of ndarray
        The bound arrays, one per input and output, shape (nnz,): `load` fills the first,
        `run` writes the second (a caller may read them, or copy outputs into inputs,
        between runs; while holding `lock` if threads share the call).
    lock : threading.Lock
    """

    def __init__(self, fn: ca.Function, stats: bool = True) -> None:
        super().__init__(fn)
        self.arrays_in = tuple(np.zeros(n) for n in self.sizes_in)
        self.arrays_out = tuple(np.zeros(n) for n in self.sizes_out)
        self._stats = bool(stats)
        self._known = frozenset(self.names_in)
        self._buffer, self._eval = fn.buffer()
        for i, a in enumerate(self.arrays_in):
            self._buffer.set_arg(i, a.data)
        for i, o in enumerate(self.arrays_out):
            self._buffer.set_res(i, o.data)
        self.lock = self._lock

    def load(self, inputs: Mapping[str, np.ndarray]) -> None:
        """Copy `inputs` (by name; a missing one is zero) into `arrays_in`."""
        if not self._known.issuperset(inputs):
            self._arrays(inputs)  # raises, naming the unknown inputs
        for name, n, a in zip(self.names_in, self.sizes_in, self.arrays_in):
            value = inputs.get(name)
            if value is None:
                a.fill(0.0)
                continue
            v = np.asarray(value, dtype=float).reshape(-1)
            if v.size != n:
                raise ValueError(f"input {name!r} of {self.fn.name()!r} has {v.size} "
                                 f"values, expected {n}")
            a[:] = v

    def run(self) -> dict:
        """Evaluate on `arrays_in` into `arrays_out`; return the statistics ({} without)."""
        self._eval()
        return read_stats(self._buffer) if self._stats else {}

    def __call__(self, inputs: Mapping[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict]:
        """Evaluate once (see `BufferedCall.__call__`)."""
        with self._lock:
            self.load(inputs)
            stats = self.run()
            outs = [o.copy() for o in self.arrays_out]
        return dict(zip(self.names_out, outs)), stats
