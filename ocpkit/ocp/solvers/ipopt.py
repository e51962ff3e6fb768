"""IPOPT: interior point with MUMPS and an exact Hessian, ocpkit's default solver.

What ocpkit sets around it:

- MUMPS for the sparse, banded KKT systems of transcribed OCPs: QAMD ordering (approximate
  minimum degree that sets aside quasi-dense rows, such as a free final time that enters
  every interval; IPOPT's automatic choice, METIS for large systems, is recomputed every
  solve and orders these matrices no better) and no matrix scaling (the
  maximum-transversal scaling is an analysis step repeated every solve). P1 multiple
  shooting at N = 3200: 0.94 -> 0.45 s a solve with the same iterations; collocation at
  N = 1600: 1.17 -> 0.94 s; N = 50: about 5 % less (``benchmarks/scaling.py``,
  ``benchmarks/unicycle.py``). Any of them can be overridden. Measured again against the
  alternatives (``python benchmarks/mumps.py --quick --repeats 3``: five library problems
  under MS RK4 and Radau 3 at N = 50, P1 at N = 400; geometric mean of the median solve
  time against these defaults in the same run): IPOPT's own defaults 1.04 (1.50 on P1
  collocation at N = 400), AMD 0.94, AMF 0.98, METIS 0.95, automatic scaling 1.02,
  ``mumps_mem_percent = 100`` 0.90, ``mumps_pivtol = 1e-4`` 0.92, none changing an
  iteration count or an optimum; every one also lost 1.5-2.9x on some problem, so on the
  shared 2-core machine none wins beyond its noise and the defaults stay.
- A warm start from a nearby solution starts at the given point and multipliers, pushed
  only slightly off the bounds, with a small barrier parameter: 1e-6, two decades above
  the tolerance, was the best of 1e-4 ... 1e-8 on P1 (alpha 1 -> 0.5 ... 3) and the P3
  plan (weight 1 -> 0.7 ... 2), never worse and reaching the same optimum as a cold
  solve; P1 after alpha 1 -> 1.2: 3 iterations (14 cold).
- MPC re-plans start at the barrier parameter they end at, a tenth of the tolerance (1e-9
  at the default 1e-8): the barrier problem need not be solved at 1e-6 first. P3 MPC in
  wind, 99 re-plans: median 2 iterations against 3 (never fewer than 3 at 1e-6, 1e-7 or
  1e-8), median step 1.48 ms against 1.75 with jit; the same closed loop (final error
  0.162, closest approach 3.092 m), no failed step.
- Option values are checked by IPOPT itself before a build (`option_values.ipopt_reason`).
"""

from __future__ import annotations

from .base import Solver
from .option_names import IPOPT_OPTIONS
from .option_values import ipopt_reason

__all__ = ["IPOPT", "MUMPS_DEFAULTS", "WARM_OPTIONS"]

#: MUMPS settings (see the module docstring).
MUMPS_DEFAULTS = {"mumps_pivot_order": 6, "mumps_scaling": 0, "mumps_permuting_scaling": 0}

#: IPOPT options of the warm-start instance (see the module docstring).
WARM_OPTIONS = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-6,
    "warm_start_bound_frac": 1e-6,
    "warm_start_slack_bound_push": 1e-6,
    "warm_start_slack_bound_frac": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
}

IPOPT = Solver(
    name="ipopt",
    plugin="ipopt",
    description="IPOPT interior point (MUMPS), exact Hessian; the default",
    defaults={
        "print_time": False,
        "error_on_fail": False,
        "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-8, "max_iter": 3000,
                  **MUMPS_DEFAULTS},
    },
    plugin_options=IPOPT_OPTIONS,
    quasi_newton={"hessian_approximation": "limited-memory"},
    warm_options=WARM_OPTIONS,
    # a second instance of the same NLP would otherwise differentiate and build them again
    warm_derivatives={"nlp_grad_f": "grad_f", "nlp_jac_g": "jac_g", "nlp_hess_l": "hess_lag"},
    mpc_mu_per_tol=0.1,
    iteration_option="ipopt.max_iter",
    time_option="ipopt.max_wall_time",
    success_statuses=frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level",
                                "Feasible_Point_Found"}),
    limit_statuses=frozenset({"Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded",
                              "Maximum_CpuTime_Exceeded"}),
    check_values=ipopt_reason,
)
