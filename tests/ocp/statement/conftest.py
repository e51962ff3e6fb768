"""Shared set-up of the statement tests: solver options tight enough to compare to 1e-8."""

import pytest

from ocpkit.ocp import DirectCollocation, MultipleShooting, SingleShooting

TIGHT = {"ipopt": {"tol": 1e-12}, "fatrop": {"fatrop": {"tol": 1e-10}},
         "sqpmethod": {"tol_pr": 1e-10, "tol_du": 1e-10}}

#: (ocpkit transcription, the Opti reference's method name, solver)
COMBOS = [
    (lambda N: MultipleShooting(N=N, integrator="euler"), "euler", "ipopt"),
    (lambda N: MultipleShooting(N=N, integrator="rk4"), "rk4", "ipopt"),
    (lambda N: SingleShooting(N=N), "rk4", "ipopt"),
    (lambda N: DirectCollocation(N=N), "radau3", "ipopt"),
    (lambda N: MultipleShooting(N=N, integrator="euler"), "euler", "fatrop"),
    (lambda N: DirectCollocation(N=N), "radau3", "fatrop"),
    (lambda N: MultipleShooting(N=N, integrator="rk4"), "rk4", "sqpmethod"),
]
COMBO_IDS = ["ms-euler-ipopt", "ms-rk4-ipopt", "ss-rk4-ipopt", "dc-ipopt", "ms-euler-fatrop",
             "dc-fatrop", "ms-rk4-sqp"]


def combos():
    return pytest.mark.parametrize("make, method, solver", COMBOS, ids=COMBO_IDS)


def assert_stagewise(nlp) -> None:
    """Every constraint row reads variables of one stage or of two adjacent stages."""
    import casadi as ca
    import numpy as np

    sp = ca.jacobian(nlp.g, nlp.w).sparsity()
    stage_of = np.concatenate([[node] * n for _, n, _, node, _ in nlp.maps.var_labels])
    rows, cols = (np.array(a) for a in sp.get_triplet())
    for r in np.unique(rows):
        stages = stage_of[cols[rows == r]]
        assert stages.max() - stages.min() <= 1, nlp.maps.row_labels[r]
