"""The NaN guard: the NLP's functions evaluated at the start point before any solver sees them.

A NaN or inf at the start point makes every solver fail, and some of them badly: fatrop
spins forever in its inertia correction (a NaN Hessian never becomes positive definite, and
its loop has no bound), or reports success after 0 iterations with NaN constraints. So
`check_start` evaluates the cost, the constraints and the gradient of the Lagrangian (with
every multiplier 1, so that each constraint's gradient counts), and for fatrop its Hessian,
at the start point moved inside the variable bounds as an interior-point method moves it
(IPOPT's ``bound_push`` rule). If anything there is not finite, the solve is not started:
`check_start` returns a result that `make_solution` turns into ``success=False`` naming the
constraint row or cost term.

The check reuses the functions the solver itself generated (``nlp_grad``, ``nlp_hess_l``),
called through a buffer: a few microseconds for P1 at N = 50.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .fastcall import BufferedCall
from .solution import Violation

if TYPE_CHECKING:
    from .nlp import NLP

__all__ = ["check_start", "pushed_start"]

#: IPOPT's default ``bound_push`` and ``bound_frac``.
_PUSH, _FRAC = 1e-2, 1e-2


def pushed_start(w0: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> np.ndarray:
    """`w0` moved strictly inside ``[lbx, ubx]`` as IPOPT moves its start point, shape (nw,).

    A fixed variable (``lbx == ubx``) is set to its value.
    """
    w = np.clip(w0, lbx, ubx)
    lo_fin, hi_fin = np.isfinite(lbx), np.isfinite(ubx)
    with np.errstate(invalid="ignore"):
        push_lo = np.where(lo_fin, _PUSH * np.maximum(1.0, np.abs(lbx)), 0.0)
        push_hi = np.where(hi_fin, _PUSH * np.maximum(1.0, np.abs(ubx)), 0.0)
        span = np.where(lo_fin & hi_fin, ubx - lbx, np.inf)
        push_lo = np.minimum(push_lo, _FRAC * span)
        push_hi = np.minimum(push_hi, _FRAC * span)
        w = np.where(lo_fin, np.maximum(w, lbx + push_lo), w)
        w = np.where(hi_fin, np.minimum(w, ubx - push_hi), w)
    fixed = lo_fin & hi_fin & (lbx == ubx)
    w[fixed] = lbx[fixed]
    return w


def _calls(nlp: "NLP") -> tuple:
    """The buffered ``nlp_grad`` (and for fatrop ``nlp_hess_l``) of `nlp`, made once."""
    cached = nlp._calls.get("guard")
    if cached is not None:
        return cached
    try:
        grad = nlp.solver.get_function("nlp_grad")
    except RuntimeError:  # a solver that made no such function: build it
        lam = type(nlp.g).sym("lam_g", nlp.g.numel())
        lag = nlp.f + ca.dot(lam, nlp.g)
        grad = ca.Function("guard_grad", [nlp.w, nlp.p, type(nlp.g).sym("lam_f"), lam],
                           [nlp.f, nlp.g, ca.gradient(lag, nlp.w)],
                           ["x", "p", "lam_f", "lam_g"], ["f", "g", "grad_gamma_x"])
    hess = None
    if nlp.preset is not None and nlp.preset.plugin == "fatrop":
        try:
            hess = nlp.solver.get_function("nlp_hess_l")
        except RuntimeError:
            hess = None
    cached = (_entry(grad, "grad_gamma_x"), _entry(hess, None) if hess is not None else None)
    nlp._calls["guard"] = cached
    return cached


class _Eval(BufferedCall):
    """`BufferedCall` without the statistics (a compiled function keeps none)."""

    def __call__(self, inputs):
        args = self._arrays(inputs)
        outs = [np.empty(n) for n in self.sizes_out]
        with self._lock:
            if self._buffer is None:
                self._buffer, self._eval = self.fn.buffer()
            for i, a in enumerate(args):
                self._buffer.set_arg(i, memoryview(a))
            for i, o in enumerate(outs):
                self._buffer.set_res(i, memoryview(o))
            self._eval()
        return dict(zip(self.names_out, outs)), {}


def _entry(fn: ca.Function, out: str | None) -> tuple:
    """A buffered call of `fn` and, for its output `out` (default: the last), the variable
    index (row) of every stored entry."""
    i = fn.index_out(out) if out is not None else fn.n_out() - 1
    sp = fn.sparsity_out(i)
    return _Eval(fn), fn.name_out(i), np.asarray(sp.row(), dtype=int)


def check_start(nlp: "NLP", w0: np.ndarray, pv: np.ndarray,
                bounds: tuple) -> tuple[dict, dict] | None:
    """Evaluate `nlp` at the start point; None if everything there is finite.

    Parameters
    ----------
    nlp : NLP
    w0 : ndarray, shape (nw,)
        The start point.
    pv : ndarray, shape (np,)
        The parameter values.
    bounds : tuple of ndarray
        ``lbx, ubx, lbg, ubg``.

    Returns
    -------
    None or (result, stats)
        When a value is not finite: a solver-like result (``x, f, g, lam_x, lam_g``) at the
        point evaluated, whose NaN entries `make_solution` names, and statistics with
        ``success=False``, the status ``Invalid_Number_Detected`` and, under
        ``"nonfinite"``, the variables whose derivatives are not finite (`Violation` list).
    """
    lbx, ubx = bounds[0], bounds[1]
    w = pushed_start(np.asarray(w0, dtype=float), lbx, ubx)
    (grad, gname, grows), hess = _calls(nlp)
    ng = nlp.maps.ng
    ones = np.ones(ng)
    outs, _ = grad({"x": w, "p": pv, "lam_f": np.ones(1), "lam_g": ones})
    f, g, dl = outs["f"], outs["g"], outs[gname]
    bad_grad = ~np.isfinite(dl)
    bad_hess = np.zeros(0, dtype=bool)
    if hess is not None and np.all(np.isfinite(f)) and np.all(np.isfinite(g)) and not bad_grad.any():
        hcall, hname, hrows = hess
        houts, _ = hcall({"x": w, "p": pv, "lam_f": np.ones(1), "lam_g": ones})
        bad_hess = ~np.isfinite(houts[hname])
    if np.all(np.isfinite(f)) and np.all(np.isfinite(g)) and not bad_grad.any() and not bad_hess.any():
        return None
    named = []
    if np.all(np.isfinite(f)) and np.all(np.isfinite(g)):  # else the values are named
        rows = grows[bad_grad] if bad_grad.any() else hess[2][bad_hess]
        what = "gradient" if bad_grad.any() else "Hessian"
        model = nlp.spec.model
        for i in np.unique(rows)[:8]:
            label = nlp.var_label(int(i), model.state_names, model.control_names)
            label = label.removeprefix("bound on ")
            named.append(Violation(f"{what} of the Lagrangian in {label} is not finite",
                                   float("inf")))
    result = {"x": w, "f": f, "g": g, "lam_x": np.zeros(nlp.maps.nw), "lam_g": np.zeros(ng)}
    stats = {"success": False, "return_status": "Invalid_Number_Detected", "iter_count": 0,
             "nonfinite": named, "guard": True}
    return result, stats
