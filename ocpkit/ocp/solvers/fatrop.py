"""fatrop: a structure-exploiting interior point for stage-wise OCPs.

What ocpkit sets around it:

- The NLP laid out stage by stage, every constraint row flagged as an equality or not, a
  free final time carried as a state. ``structure_detection = "manual"``: the builder
  hands fatrop the stage sizes read off its layout (`ocpkit.ocp.nlp.stages`) instead of
  CasADi detecting them from the Jacobian's sparsity; where the layout is not known (a
  `Trajectory`'s phases) or not stage-wise, CasADi detects them (``"auto"``). Either way
  CasADi 3.8's plugin then builds its block sparsities in time quadratic in N
  (``FatropInterface::blocksparsity``), so the manual structure does not shorten the
  build (``benchmarks/fatrop_build.py``).
- No soft restoration (``soft_rest_pd_error_reduction_factor = 0``): its trial step skips
  the evaluation check, so a point with NaN dynamics could be accepted and fatrop then spun
  forever (`ocpkit.ocp.solvers.sanitize`). P1 at N = 50 and 200, P3 at N = 50: the same
  iterations and optimum, solve time within 2 % (``benchmarks/fatrop_soft_resto.py``).
- A NaN-safe cost (`ocpkit.ocp.solvers.sanitize`), the Hessian checked at the start point
  (`ocpkit.ocp.session.guard`), and the objective scaled by IPOPT's gradient rule, since
  fatrop scales none of its own (`ocpkit.ocp.solvers.scaling`).
- Warm starts (fatrop takes no multipliers from CasADi) with a small barrier parameter,
  1e-6. P1 after alpha 1 -> 1.2: 5 iterations (11 at fatrop's default).
- MPC re-plans with 1e-6 and ``bound_push = 1e-8`` (fatrop's default push, 1e-2, moves
  the shifted plan off the bounds it holds active): on the P3 MPC in wind 515 iterations in
  99 re-plans against 648 with 1e-4 and the default push (797 with 1e-6 and it), at most
  23 a step against 27, the median 4 against 5; the unicycle of
  ``benchmarks/mpc_auto.py`` 635 against 824, a double-integrator regulator (three runs of
  60 re-plans) 1308 against 1490; the same closed loops, no step failed that did not fail
  with the old settings. ``mu_init = 1e-5`` (with the small push) lost a P3 step.
"""

from __future__ import annotations

from .base import Solver

__all__ = ["FATROP"]

FATROP = Solver(
    name="fatrop",
    plugin="fatrop",
    description="fatrop: structure-exploiting interior point for stage-wise OCPs",
    defaults={
        "print_time": False,
        "error_on_fail": False,
        "structure_detection": "manual",
        "fatrop": {"print_level": 0, "tol": 1e-8, "max_iter": 3000,
                   "soft_rest_pd_error_reduction_factor": 0.0},
    },
    stagewise=True,
    equality_flags=True,
    scale_objective=True,
    nan_sentinel=True,
    guard_hessian=True,
    warm_options={"mu_init": 1e-6},
    mpc_warm_options={"mu_init": 1e-6, "bound_push": 1e-8},
    iteration_option="fatrop.max_iter",
    success_statuses=frozenset({"SOLVER_RET_SUCCESS"}),
    limit_statuses=frozenset({"SOLVER_RET_LIMITED"}),
)
