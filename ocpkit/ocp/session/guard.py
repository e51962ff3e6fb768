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
called through a buffer. Where the expression graph proves that nothing can be NaN or inf
at finite variables (`ocpkit.ocp.solvers.hazard`, already run for the solvers that the
watchdog guards, which also reads whether the cost can be), a start point that is finite and below
`MODEST` in magnitude needs no evaluation: fatrop's one-iteration library problems spent
0.11-0.13 ms of their 1.1-1.2 ms re-solves here.
"""

from __future__ import annotations

import threading
import weakref
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ..solution.solution import Violation
from ..solvers.sanitize import SENTINEL, restore_nonfinite
from ..solvers.watchdog import needs_watchdog

if TYPE_CHECKING:
    from ..nlp.builder import NLP

__all__ = ["check_start", "pushed_start", "over_constrained", "OVER_CONSTRAINED"]

#: IPOPT's default ``bound_push`` and ``bound_frac``.
_PUSH, _FRAC = 1e-2, 1e-2

#: Start points and parameters at most this large in magnitude cannot overflow a product
#: of finite values (the hazard analysis's one assumption), so a proven NLP skips the check.
MODEST = 1e8


def pushed_start(w0: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> np.ndarray:
    """`w0` moved strictly inside ``[lbx, ubx]`` as IPOPT moves its start point, shape (nw,).

    Each finite bound pushes by ``1e-2 max(1, |bound|)``, at most 1e-2 of the range; a
    fixed variable (``lbx == ubx``) takes its value.
    """
    lo, hi = _push(lbx, ubx)
    return np.clip(w0, lo, hi)


class _Eval:
    """One CasADi function evaluated into preallocated numpy buffers (no copies, no
    statistics: a compiled function keeps none). Inputs are set by name, once for those
    that do not change (the multipliers, all 1).
    """

    def __init__(self, fn: ca.Function, out: str | None) -> None:
        self.fn = fn
        self.buffer, self.run = fn.buffer()
        self.ins = {fn.name_in(i): np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())}
        for name, arr in self.ins.items():
            if name.startswith("lam"):
                arr[:] = 1.0
        for i in range(fn.n_in()):
            self.buffer.set_arg(i, self.ins[fn.name_in(i)].data)
        self.outs = [np.empty(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, o in enumerate(self.outs):
            self.buffer.set_res(i, o.data)
        self.names = fn.name_out()
        self.watch = fn.index_out(out) if out is not None else fn.n_out() - 1
        #: The variable index (row) of every stored entry of the watched output.
        self.rows = np.asarray(fn.sparsity_out(self.watch).row(), dtype=int)
        self.lock = threading.Lock()

    def _set_p(self, pv: np.ndarray) -> None:
        p = self.ins.get("p")
        if p is None or not p.size:
            return
        p[:pv.size] = pv
        p[pv.size:] = 1.0  # fatrop's objective scale (`ocpkit.ocp.solvers.scaling`): unscaled here

    def __call__(self, w: np.ndarray, pv: np.ndarray) -> dict[str, np.ndarray]:
        with self.lock:
            self.ins["x"][:] = w
            self._set_p(pv)
            self.run()
            return {name: o.copy() for name, o in zip(self.names, self.outs)}

    def finite(self, w: np.ndarray, pv: np.ndarray) -> bool:
        """Whether every output at ``(w, pv)`` is finite (no copies: the fast path)."""
        with self.lock:
            self.ins["x"][:] = w
            self._set_p(pv)
            self.run()
            return all(np.isfinite(o).all() and not (np.abs(o) >= SENTINEL).any()
                       for o in self.outs)


class _Guard:
    """The functions and the bound push of one NLP, made once (kept in ``nlp._calls``).

    The functions are made at the first evaluation: an NLP proven free of NaN and inf
    (`proven`) whose starts are modest never needs them.
    """

    def __init__(self, nlp: "NLP") -> None:
        self._nlp = weakref.ref(nlp)  # the NLP keeps its guard: no reference cycle
        self._grad: _Eval | None = None
        self._hess: _Eval | None = None
        self._made = False
        #: No NaN or inf is possible at finite, `MODEST` points (see the module docstring).
        self.proven = _proven_finite(nlp)
        self._bounds_key: bytes | None = None
        # computed by `window` from the bounds (before any check)
        self._lo = self._hi = np.zeros(0)
        self._fixed = np.zeros(0, dtype=bool)

    def _make(self) -> None:
        nlp = self._nlp()
        assert nlp is not None  # called from a check of this NLP
        try:
            grad = nlp.solver.get_function("nlp_grad")
        except RuntimeError:  # a solver that made no such function: build it
            lam = type(nlp.g).sym("lam_g", nlp.g.numel())
            lam_f = type(nlp.g).sym("lam_f")
            lag = lam_f * nlp.f + ca.dot(lam, nlp.g)
            grad = ca.Function("guard_grad", [nlp.w, nlp.p, lam_f, lam],
                               [nlp.f, nlp.g, ca.gradient(lag, nlp.w)],
                               ["x", "p", "lam_f", "lam_g"], ["f", "g", "grad_gamma_x"])
        self._grad = _Eval(grad, "grad_gamma_x")
        if nlp.preset is not None and nlp.preset.guard_hessian:  # `Solver.guard_hessian`
            try:
                self._hess = _Eval(nlp.solver.get_function("nlp_hess_l"), None)
            except RuntimeError:
                self._hess = None
        self._made = True

    @property
    def grad(self) -> _Eval:
        """The cost, constraints and gradient of the Lagrangian (made on first use)."""
        if not self._made:
            self._make()
        assert self._grad is not None
        return self._grad

    @property
    def hess(self) -> _Eval | None:
        """The Hessian of the Lagrangian where the solver is guarded on it (fatrop), else None."""
        if not self._made:
            self._make()
        return self._hess

    @property
    def fixed_rows(self) -> np.ndarray:
        """Whether each stored entry of the gradient is a fixed variable's (``lbx == ubx``)."""
        return self._fixed[self.grad.rows]

    def window(self, lbx: np.ndarray, ubx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``[lo, hi]``: the bounds pushed inward (`pushed_start`), recomputed when they change."""
        key = lbx.tobytes() + ubx.tobytes()
        if key != self._bounds_key:
            self._lo, self._hi = _push(lbx, ubx)
            self._fixed = lbx == ubx
            self._bounds_key = key
        return self._lo, self._hi


def _proven_finite(nlp: "NLP") -> bool:
    """Whether the cost, the constraints and their derivatives are finite wherever the
    variables and parameters are (overflow aside), for an NLP whose solver runs the hazard
    analysis anyway (`NLP.watchdog_reason`); False for the others, which keep the check.
    """
    plugin = None if nlp.preset is None else nlp.preset.plugin
    if not needs_watchdog(plugin) or nlp.watchdog_reason() is not None:
        return False
    return nlp.nonfinite_cost_reason() is None  # found by the same pass


def _modest(a: np.ndarray) -> bool:
    """Every entry finite and at most `MODEST` in magnitude."""
    return bool(a.size == 0 or np.abs(a).max() <= MODEST)  # NaN compares False


def _push(lbx: np.ndarray, ubx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo_fin, hi_fin = np.isfinite(lbx), np.isfinite(ubx)
    with np.errstate(invalid="ignore"):
        push_lo = np.where(lo_fin, _PUSH * np.maximum(1.0, np.abs(lbx)), 0.0)
        push_hi = np.where(hi_fin, _PUSH * np.maximum(1.0, np.abs(ubx)), 0.0)
        span = np.where(lo_fin & hi_fin, ubx - lbx, np.inf)
        lo = np.where(lo_fin, lbx + np.minimum(push_lo, _FRAC * span), -np.inf)
        hi = np.where(hi_fin, ubx - np.minimum(push_hi, _FRAC * span), np.inf)
    fixed = lo_fin & hi_fin & (lbx == ubx)
    lo[fixed] = hi[fixed] = lbx[fixed]
    return lo, hi


def _guard(nlp: "NLP") -> _Guard:
    cached = nlp._calls.get("guard")
    if cached is None:
        cached = nlp._calls["guard"] = _Guard(nlp)
    return cached


def check_start(nlp: "NLP", w0: np.ndarray, pv: np.ndarray,
                bounds: tuple) -> tuple[dict, dict] | None:
    """Evaluate `nlp` at the start point; None if everything there is finite.

    Parameters
    ----------
    nlp : NLP
        The built NLP whose functions are evaluated.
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
    guard = _guard(nlp)
    lo, hi = guard.window(lbx, ubx)
    w = np.clip(np.asarray(w0, dtype=float), lo, hi)
    pv = np.asarray(pv, dtype=float)
    if guard.proven and _modest(w) and _modest(pv):
        return None  # nothing can be NaN or inf here: proven from the expressions
    try:
        if guard.grad.finite(w, pv) and (guard.hess is None or guard.hess.finite(w, pv)):
            return None  # the common case, in a few microseconds
        outs = guard.grad(w, pv)
    except RuntimeError as exc:  # an integrator that fails on NaN (CVODES), say
        return _unevaluable(nlp, w, exc)
    f, g = restore_nonfinite(outs["f"]), restore_nonfinite(outs["g"])  # fatrop's sentinel
    dl = outs["grad_gamma_x"]
    values_ok = bool(np.isfinite(f).all() and np.isfinite(g).all())
    bad_grad = ~np.isfinite(dl)
    if guard.hess is None:  # IPOPT and SQP never step in a fixed variable
        bad_grad &= ~guard.fixed_rows
    bad_hess = np.zeros(0, dtype=bool)
    if guard.hess is not None and values_ok and not bad_grad.any():
        houts = guard.hess(w, pv)
        bad_hess = ~np.isfinite(houts[guard.hess.names[guard.hess.watch]])
    if values_ok and not bad_grad.any() and not bad_hess.any():
        return None
    ng = nlp.maps.ng
    named = []
    if np.all(np.isfinite(f)) and np.all(np.isfinite(g)):  # else the values are named
        if bad_grad.any():
            rows = guard.grad.rows[bad_grad]
        else:
            assert guard.hess is not None  # a bad Hessian entry: the Hessian is watched
            rows = guard.hess.rows[bad_hess]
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


def _unevaluable(nlp: "NLP", w: np.ndarray, exc: RuntimeError) -> tuple[dict, dict]:
    """The guard's result when the NLP's functions raise at the start point."""
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    reason = lines[-1] if lines else type(exc).__name__
    named = [Violation(f"the cost and constraints cannot be evaluated at the start point "
                       f"({reason[:200]})", float("inf"))]
    result = {"x": w, "f": np.full(1, np.nan), "g": np.full(nlp.maps.ng, np.nan),
              "lam_x": np.zeros(nlp.maps.nw), "lam_g": np.zeros(nlp.maps.ng)}
    stats = {"success": False, "return_status": "Invalid_Number_Detected", "iter_count": 0,
             "nonfinite": named, "guard": True}
    return result, stats


#: The status of a solve that was not started because the NLP is over-constrained (IPOPT's
#: word for it).
OVER_CONSTRAINED = "Not_Enough_Degrees_Of_Freedom"


def over_constrained(nlp: "NLP", bounds: tuple) -> str | None:
    """Why `nlp` with `bounds` has more equality constraints than free variables, or None.

    Such an NLP has no solution unless equalities repeat each other; IPOPT stops at once
    (with a raw warning and an iteration count it never set), so no solver is started
    (a tiny `N` with boundary conditions and equality path constraints, say).

    Parameters
    ----------
    nlp : NLP
        The built NLP.
    bounds : tuple of ndarray
        ``lbx, ubx, lbg, ubg``.

    Returns
    -------
    str or None
        The counts and what to change.
    """
    lbx, ubx, lbg, ubg = bounds
    n_eq = int(np.count_nonzero(np.asarray(lbg) == np.asarray(ubg)))
    n_free = int(np.count_nonzero(np.asarray(lbx) < np.asarray(ubx)))
    if n_eq <= n_free:
        return None
    n = getattr(nlp.transcription, "N", None)
    where = f"raise `N` (now {n}) or" if n is not None else ""
    return (f"the NLP has {n_eq} equality constraints but only {n_free} free variables "
            f"(over-constrained); {where} drop boundary conditions or equality constraints")
