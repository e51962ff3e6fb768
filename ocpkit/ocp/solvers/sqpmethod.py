"""sqpmethod: CasADi's SQP, with qpOASES (the default), OSQP or qrqp as QP solver.

What ocpkit sets around it:

- Quiet output: no header, iterations or status lines, and qpOASES's banner (printed
  whatever its ``printLevel``) filtered out (`ocpkit.ocp.solvers.quiet`).
- The QP solver checked by name (``qpsol``) and its options by the QP solver's option
  names before a build, with quiet defaults of its own (`finish_options`).
- A fresh instance for every solve with qpOASES or OSQP, which hot-start from the previous
  call's workspace, so that identical solves give identical results
  (`ocpkit.ocp.solvers.repeatable`); qrqp repeats itself as it is.
- Warm starts take the multipliers as they are (no second instance); as an active-set
  method it wants those of inactive constraints exactly zero (an interior point's tiny
  ones are zeroed by the MPC). It runs the MPC's real-time iterations.
- The one solver CasADi generates self-contained C for, with ``qpsol = "qrqp"``
  (CasADi's own active-set QP solver).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca

from ..._validation import check_options
from ...errors import OptionError
from .base import Solver, merge_options

__all__ = ["SQPMETHOD", "QPSOLS", "QPSOL_DEFAULTS", "STATEFUL_QPSOLS"]

#: The QP solvers ocpkit accepts.
QPSOLS = ("qpoases", "osqp", "qrqp")
#: QP solvers that warm-start from the previous call's workspace (qrqp does not).
STATEFUL_QPSOLS = ("qpoases", "osqp")
_GENERAL_CONIC = frozenset(
    {"error_on_fail", "print_time", "record_time", "verbose", "discrete", "print_problem",
     "print_info", "print_out", "print_in", "equality"}
)
#: Quiet defaults of each QP solver's options.
QPSOL_DEFAULTS: dict[str, dict[str, Any]] = {
    "qpoases": {"printLevel": "none", "error_on_fail": False},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False,
             "error_on_fail": False},
    "osqp": {"error_on_fail": False, "osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9,
                                                "max_iter": 10000, "polish": True}},
}


def finish_options(opts: dict[str, Any]) -> dict[str, Any]:
    """Check ``qpsol`` and the QP solver's option names; add its quiet defaults."""
    qpsol = opts.get("qpsol")
    if qpsol not in QPSOLS or not ca.has_conic(qpsol):
        raise OptionError(
            f"`qpsol` must be one of {', '.join(QPSOLS)} for sqpmethod, got {qpsol!r}"
        )
    qp_user = opts.get("qpsol_options", {})
    valid = set(ca.conic_options(qpsol)) | _GENERAL_CONIC
    check_options(qp_user, valid, f"{qpsol} option")
    opts["qpsol_options"] = merge_options(QPSOL_DEFAULTS[qpsol], qp_user)
    return opts


def keeps_state(options: Mapping[str, Any]) -> bool:
    """Whether sqpmethod built with `options` hot-starts from its previous call (its QP
    solver keeps a workspace).
    """
    return options.get("qpsol", "qpoases") in STATEFUL_QPSOLS


SQPMETHOD = Solver(
    name="sqpmethod",
    plugin="sqpmethod",
    description="CasADi SQP with qpOASES (default) or OSQP as QP solver; a warm-start solver",
    defaults={
        "print_time": False,
        "error_on_fail": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "qpsol": "qpoases",
        "convexify_strategy": "regularize",
        "max_iter": 500,
        "tol_pr": 1e-8,
        "tol_du": 1e-8,
    },
    quasi_newton={"hessian_approximation": "limited-memory"},
    active_set=True,
    real_time=True,
    iteration_option="max_iter",
    success_statuses=frozenset({"Solve_Succeeded"}),
    limit_statuses=frozenset({"Maximum_Iterations_Exceeded"}),
    banner=True,
    fresh_instance_when=keeps_state,
    # a second instance would otherwise differentiate again: 3x the build time
    fresh_derivatives={"nlp_hess_l": "hess_lag", "nlp_jac_fg": "jac_fg"},
    finish_options=finish_options,
    codegen_options={"qpsol": "qrqp"},
    real_time_defaults={"qpsol": "qrqp"},
)
