"""Real-time iterations: one SQP step of an MPC re-plan as one CasADi function.

`MPC(real_time=True)` takes one SQP step per re-plan from the shifted last plan (the
real-time iteration of Diehl et al.). CasADi's ``sqpmethod`` with ``max_iter = 1`` takes that
step, and then evaluates the Jacobian once more, runs its line search and its bookkeeping:
about as much time again as the step's QP on the P3 MPC. `RealTimeIteration` builds the
step alone, as one function of the NLP's numbers:

1. at the start point ``w``: the Hessian of the Lagrangian ``f + lam_g' g``, convexified
   for ``convexify_strategy="regularize"`` (the default; sqpmethod's option of that name)
   by the least multiple of the identity that lifts the Gershgorin lower bound of its
   eigenvalues to `margin`, the gradient of the cost, the constraints and their Jacobian;
2. the QP ``min 1/2 d'H d + grad' d`` subject to ``lbg <= g + J d <= ubg`` and ``lbx <= w + d
   <= ubx``, by the NLP's QP solver (``qpsol``, qrqp say), warm-started with the multipliers;
3. the full step ``w + d``, the QP's multipliers, and the cost and constraints there.

With ``jit=True`` the whole function is compiled, the QP solver included when CasADi
generates its C code (qrqp); with another QP solver (qpOASES, OSQP) the derivatives are
compiled and the QP solver is called from the library. With ``jit="auto"`` (qrqp only)
the first calls run interpreted while a detached child compiles the whole function into
the cache (`ocpkit._casadi.background`); a later call switches to it. Where the Hessian needs no
regularization the step is sqpmethod's full step; there is no line search: a real-time
iteration takes the full step. A QP that fails leaves its linearized constraints violated;
the step reports it (``qp_violation``) and `MPC` treats it as a failed re-plan.

P3 MPC in wind (``benchmarks/mpc.py``): 0.28 ms a re-plan compiled, against 0.38 ms with
sqpmethod's loop compiled.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from .._casadi.background import BackgroundCompile, auto_enabled
from .._casadi.fastcall import PinnedCall
from .._casadi.jit import functions_code
from ..errors import OptionError
from ..ocp.solvers.quiet import no_banner

__all__ = ["RealTimeIteration", "RTI_STATUS", "QP_FAILED", "CONVEXIFY", "CODEGEN_QPSOLS"]

#: Status of an accepted step (sqpmethod's for a spent iteration budget, so that `MPC`'s
#: budget rule applies it as it applies sqpmethod's).
RTI_STATUS = "Maximum_Iterations_Exceeded"
#: Status of a step whose QP left its linearized constraints violated.
QP_FAILED = "QP_Failed"
#: The convexifications built here (others: use ``sqpmethod`` itself).
CONVEXIFY = ("regularize", "none")
#: QP plugins whose C code CasADi generates: with them ``jit=True`` compiles the whole step.
CODEGEN_QPSOLS = ("qrqp",)
_INPUTS = ("x0", "p", "lam_x0", "lam_g0", "lbx", "ubx", "lbg", "ubg")
_OUTPUTS = ("x", "lam_x", "lam_g", "f", "g", "qp_violation")


def _regularized(H: ca.SX, margin: float) -> ca.SX:
    """`H` plus ``r I``, with ``r`` the least that lifts its Gershgorin lower bound to `margin`."""
    n = H.size1()
    H = H + ca.SX.zeros(ca.Sparsity.diag(n))  # a structural diagonal, for the shift
    d = ca.diag(H)
    off = ca.sum2(ca.fabs(H)) - ca.fabs(d)
    lower = ca.mmin(d - off) if n else ca.SX(0)
    return H + ca.fmax(0.0, margin - lower) * ca.SX.eye(n)


class RealTimeIteration:
    """One SQP step of an NLP (see the module), called as ``res, stats = rti(inputs)``.

    Parameters
    ----------
    w, p, f, g : casadi.SX
        The NLP: variables (nw, 1), parameters (np, 1), cost (1, 1), constraints (ng, 1).
    qpsol : str
        A CasADi ``conic`` plugin ("qrqp", "qpoases", "osqp", ...).
    qpsol_options : mapping, optional
    convexify : {"regularize", "none"}
    margin : float
        Smallest Gershgorin eigenvalue bound after ``"regularize"`` (sqpmethod's
        ``convexify_margin``).
    steps : int
        SQP steps per call (each re-linearizes; 1 for real-time iterations).
    jit : bool or "auto"
        Compile the step (`ocpkit._casadi.jit.compiled_functions`); falls back, with a warning,
        to the interpreted function. ``"auto"``: compile the whole step in the background
        (qrqp; with another QP solver: interpreted) and switch to it once ready.
    qp_tol : float
        Largest violation of the QP's linearized constraints and bounds at its solution for
        the step to count as taken.

    Attributes
    ----------
    fn : casadi.Function
        ``(x0, p, lam_x0, lam_g0, lbx, ubx, lbg, ubg) -> (x, lam_x, lam_g, f, g,
        qp_violation)``.
    """

    def __init__(self, w: ca.SX, p: ca.SX, f: ca.SX, g: ca.SX, *, qpsol: str = "qrqp",
                 qpsol_options: Mapping[str, Any] | None = None, convexify: str = "regularize",
                 margin: float = 1e-7, steps: int = 1, jit: bool | str = False,
                 qp_tol: float = 1e-6) -> None:
        if convexify not in CONVEXIFY:
            raise OptionError(f"`convexify_strategy` {convexify!r}: real-time iterations "
                              f"build {CONVEXIFY}")
        if not isinstance(steps, int) or steps < 1:
            raise ValueError(f"`steps` must be an integer >= 1, got {steps!r}")
        self.steps, self.qp_tol = steps, float(qp_tol)
        nw, ng = int(w.numel()), int(g.numel())
        lam = ca.SX.sym("lam_g", ng)
        H = ca.hessian(f + ca.dot(lam, g), w)[0]
        H = _regularized(H, margin) if convexify == "regularize" else H
        J = ca.jacobian(g, w)
        data = ca.Function("rti_qp_data", [w, p, lam], [H, ca.gradient(f, w), g, J, f])
        fg = ca.Function("rti_fg", [w, p], [f, g])
        whole = jit is True and qpsol in CODEGEN_QPSOLS  # else compile the derivatives only
        if jit is True and not whole:
            from .._casadi.jit import compiled_functions

            library = compiled_functions([data, fg], "rti_data")
            if library is not None:
                data, fg = ca.external(data.name(), library), ca.external(fg.name(), library)
        opts = {"error_on_fail": False, **dict(qpsol_options or {})}
        with no_banner():  # qpOASES prints its licence at every build; others pass through
            qp = ca.conic("rti_qp", qpsol, {"h": H.sparsity(), "a": J.sparsity()}, opts)
        W, P = ca.MX.sym("x0", nw), ca.MX.sym("p", p.numel())
        LX, LG = ca.MX.sym("lam_x0", nw), ca.MX.sym("lam_g0", ng)
        LBX, UBX = ca.MX.sym("lbx", nw), ca.MX.sym("ubx", nw)
        LBG, UBG = ca.MX.sym("lbg", ng), ca.MX.sym("ubg", ng)
        Hk, grad, gk, Jk, _ = data(W, P, LG)
        lba, uba, lbd, ubd = LBG - gk, UBG - gk, LBX - W, UBX - W
        sol = qp(h=Hk, g=grad, a=Jk, lba=lba, uba=uba, lbx=lbd, ubx=ubd, lam_x0=LX, lam_a0=LG)
        d, Ad = sol["x"], ca.mtimes(Jk, sol["x"])
        worst = ca.mmax(ca.vertcat(0.0, lbd - d, d - ubd, lba - Ad, Ad - uba))
        fn_new, g_new = fg(W + d, P)
        fn = ca.Function("rti_step", [W, P, LX, LG, LBX, UBX, LBG, UBG],
                         [W + d, sol["lam_x"], sol["lam_a"], fn_new, g_new, worst],
                         list(_INPUTS), list(_OUTPUTS))
        if whole:
            from .._casadi.jit import compiled_functions

            library = compiled_functions([fn], "rti_step")
            if library is not None:
                fn = ca.external("rti_step", library)
        self.fn = fn
        self._call = PinnedCall(fn, stats=False)
        self._first = True  # qpOASES prints its banner again at the first solve
        #: jit="auto": what decides the step (its derivatives, the QP's plugin and options),
        #: then its background compile; None when there is none (any more)
        self._auto: Any = None
        if jit == "auto" and qpsol in CODEGEN_QPSOLS and auto_enabled():
            self._auto = (data, fg, repr((qpsol, sorted(opts.items()))))

    def _switch_when_ready(self) -> None:
        """``jit="auto"``: start (first call) or poll the compile; use the library once ready."""
        if isinstance(self._auto, tuple):
            data, fg, extra = self._auto
            key = data.serialize().encode() + fg.serialize().encode() + extra.encode()
            self._auto = BackgroundCompile.start(  # launched at the next call: not in this one
                key, "rti_step", functools.partial(functions_code, [self.fn], "rti_step"),
                launch=False)
            if self._auto is None:
                return
        else:
            self._auto.launch()
        library = self._auto.poll()
        if library is None:
            if self._auto.failed:
                self._auto = None
            return
        self._auto = None
        self.fn = ca.external("rti_step", library)
        self._call = PinnedCall(self.fn, stats=False)

    def __call__(self, inputs: Mapping[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict]:
        """Take the steps from ``inputs["x0"]`` with the multipliers ``lam_x0, lam_g0``.

        Returns
        -------
        res : dict of str to ndarray
            ``x, lam_x, lam_g, f, g`` after the steps, ``qp_violation`` of the last QP.
        stats : dict
            ``success`` (False: an iteration, not a converged solve), ``return_status``
            (`RTI_STATUS`, or `QP_FAILED` when a QP left its constraints violated by more
            than `qp_tol`), ``unified_return_status``, ``iter_count``.
        """
        if self._auto is not None:
            self._switch_when_ready()
        status, k, call = RTI_STATUS, 0, self._call
        x, lam_x, lam_g, worst = (call.arrays_out[i] for i in (0, 1, 2, 5))
        quiet = no_banner() if self._first else contextlib.nullcontext()
        self._first = False
        with call.lock, quiet:
            call.load(inputs)
            for k in range(1, self.steps + 1):
                call.run()
                if not worst[0] <= self.qp_tol:  # NaN included
                    status = QP_FAILED
                    break
                if k < self.steps:  # the next step starts where this one ended
                    for i, out in ((0, x), (2, lam_x), (3, lam_g)):
                        call.arrays_in[i][:] = out
            res = {name: o.copy() for name, o in zip(_OUTPUTS, call.arrays_out)}
        stats = {"success": False, "return_status": status, "iter_count": k,
                 "unified_return_status": "SOLVER_RET_LIMITED" if status == RTI_STATUS
                 else "SOLVER_RET_UNKNOWN"}
        return res, stats
