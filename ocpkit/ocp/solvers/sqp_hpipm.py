"""sqp_hpipm: CasADi's SQP with HPIPM, a Riccati-based interior-point QP solver that uses
the NLP's stage structure.

What ocpkit sets around it:

- The NLP laid out stage by stage, as for fatrop, and its stage structure (``N``, ``nx``,
  ``nu``, ``ng`` of `ocpkit.ocp.nlp.stages`) handed to HPIPM at build: each QP costs
  O(N) Riccati steps. A layout HPIPM cannot take is refused before anything is built: a
  transcription without states at every node (single shooting) or with shaped controls
  (the next node's control coefficients enter an interval) by the stage-wise checks, any
  other row or cost coupling non-adjacent stages by `OCPDefinitionError` naming the row;
  ``elastic_mode`` (slack variables) and a limited-memory Hessian (dense) by `OptionError`.
- The exact Hessian of the Lagrangian, each block's eigenvalues below ``convexify_margin``
  lifted to it (``"eigen-clip"``; the blocks are the strongly connected components of the
  Hessian's sparsity, the stage blocks, so HPIPM's structure is kept), and sqpmethod's
  line search. P1 at N = 50: 10 iterations; with ``"regularize"`` (one Gershgorin shift of
  the whole Hessian) 500 iterations and not converged. ocpkit computes the eigenvalues
  itself, with LAPACK (`ocpkit.ocp.solvers.convexify`), and hands sqpmethod the
  convexified Hessian as its ``hess_lag`` (its own convexification off): CasADi's
  eigenvalue iteration stalls on blocks whose tridiagonal form splits inside (the P3 plan,
  collocation of P1: a pair of eigenvalues ``+-a`` beside round-off entries), gives up
  after ``max_iter_eig`` iterations, and sqpmethod then stops inside the iteration without
  a status. ``convexify_strategy="none"`` hands HPIPM the exact Hessian: its Riccati
  recursion takes indefinite stage blocks while its reduced Hessians stay positive, and
  near a solution whose Hessian is indefinite (an active obstacle constraint) SQP then
  converges where eigen-clip's changed Hessian crawls linearly (P3's MPC plans: 33
  iterations against more than 400); from a poor guess (the free-time problems) its steps
  diverge. At most 100 iterations: the converged solves of the bench library take 2 to
  43 (`benchmarks/hpipm.py`, N = 50), and a diverging one (the isoperimetric problem) then
  fails in 0.2 s instead of 1 s. From the library's guesses the free-time plans with
  obstacles (P3) end in other local optima than IPOPT's (P3 has many; SQP's full steps
  leave the guess's neighbourhood in the first iterations), so `solver="auto"` keeps
  IPOPT for them.
- HPIPM's infinite bounds replaced by +-1e4 (``inf``): it bounds every variable, and at its
  default of 1e8 it stops at its iteration limit whenever a variable is fixed at a nonzero
  value (the answer right, the status a failure). 1e4 bounds each QP step. Its residual
  tolerances at 1e-9, under sqpmethod's 1e-8: at 1e-10 the same SQP iterates (P1, RK4 and
  Radau collocation at N = 50: the same iterations, costs within 2e-10) took twice as long,
  HPIPM's last iterations spent on digits that the next linearization discards.
- HPIPM keeps no workspace between calls: identical solves repeat themselves (no fresh
  instance) and it is an interior point (no zeroed multipliers for warm starts).
- It runs the MPC's real-time iterations with HPIPM as their QP solver and the Gershgorin
  shift that `ocpkit.controllers.rti` builds as one function (``real_time_defaults``).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from ..._validation import check_options
from ...errors import OptionError
from .base import Solver, merge_options
from .convexify import hessian_options

__all__ = ["SQP_HPIPM", "HPIPM_DEFAULTS"]

_STRUCTURE = frozenset({"N", "nx", "nu", "ng"})
_GENERAL_CONIC = frozenset({"error_on_fail", "print_time", "record_time", "verbose",
                            "print_problem", "print_info", "print_out", "print_in"})
#: HPIPM's options under ocpkit's defaults (see the module docstring).
HPIPM_DEFAULTS: dict[str, Any] = {
    "error_on_fail": False,
    "inf": 1e4,
    "hpipm": {"mode": "balance", "res_g_max": 1e-9, "res_b_max": 1e-9, "res_d_max": 1e-9,
              "res_m_max": 1e-9, "iter_max": 100},
}


def finish_options(opts: dict[str, Any]) -> dict[str, Any]:
    """Check that ``qpsol`` is HPIPM and the names of its options; add ocpkit's defaults.

    Raises
    ------
    OptionError
        For another ``qpsol``, an unknown HPIPM option, or a stage structure of the user's
        (``N``, ``nx``, ``nu``, ``ng``: ocpkit computes it from the NLP).
    """
    qpsol = opts.get("qpsol")
    if qpsol != "hpipm" or not ca.has_conic("hpipm"):
        raise OptionError(f"`qpsol` must be 'hpipm' for sqp_hpipm, got {qpsol!r} (another QP "
                          "solver: solver='sqpmethod')")
    if opts.get("elastic_mode"):
        raise OptionError("`elastic_mode` adds slack variables outside the stage structure "
                          "HPIPM takes; use solver='sqpmethod' for it")
    if opts.get("hessian_approximation", "exact") != "exact":
        raise OptionError("`hessian_approximation` must be 'exact' for sqp_hpipm (a "
                          "limited-memory Hessian is dense, outside the stage blocks)")
    user = opts.get("qpsol_options", {})
    given = sorted(_STRUCTURE & set(user))
    if given:
        raise OptionError(f"`qpsol_options` {given}: the stage structure is computed from the "
                          "NLP; leave it out")
    check_options(user, set(ca.conic_options("hpipm")) | _GENERAL_CONIC, "hpipm option")
    opts["qpsol_options"] = merge_options(HPIPM_DEFAULTS, user)
    return opts


def structure_options(structure: Any) -> dict[str, Any]:
    """The HPIPM options of a stage structure (`ocpkit.ocp.nlp.stages.StageStructure`)."""
    return {"qpsol_options": {"N": int(structure.N), "nx": list(structure.nx),
                              "nu": list(structure.nu), "ng": list(structure.ng)}}


SQP_HPIPM = Solver(
    name="sqp_hpipm",
    plugin="sqpmethod",
    description="CasADi SQP with HPIPM (Riccati interior-point QPs on the stage structure)",
    defaults={
        "print_time": False,
        "error_on_fail": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "qpsol": "hpipm",
        "convexify_strategy": "eigen-clip",  # computed by ocpkit (`problem_options`)
        "max_iter": 100,
        "tol_pr": 1e-8,
        "tol_du": 1e-8,
    },
    stagewise=True,
    equality_flags=True,
    real_time=True,
    iteration_option="max_iter",
    success_statuses=frozenset({"Solve_Succeeded"}),
    limit_statuses=frozenset({"Maximum_Iterations_Exceeded"}),
    finish_options=finish_options,
    structure_options=structure_options,
    problem_options=hessian_options,  # the eigen-clip Hessian as hess_lag (see above)
    # one step per re-plan: the Gershgorin shift that RealTimeIteration builds as one function
    real_time_defaults={"convexify_strategy": "regularize"},
)
