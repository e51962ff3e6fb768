"""Guards for the statement refactor: problems with none of the new terms build the same NLP.

Frozen before the refactor (issue 12, ``shared/design/statement-refactor.md``): numbers of
variables, constraint rows, Jacobian and Hessian nonzeros, and a digest of every row label
and variable label, per problem, transcription and solver.
"""

import hashlib

import pytest

from ocpkit.bench.reference import p1_ocp, p3_ocp
from ocpkit.ocp import DirectCollocation, MultipleShooting, SingleShooting


def _digest(items) -> str:
    return hashlib.sha256("\n".join(map(str, items)).encode()).hexdigest()[:16]


# (problem, transcription, solver) -> ((nw, ng, nnz_jac, nnz_hess), row digest, var digest)
# fatrop's Hessian has more (structural) nonzeros than the statement's since its cost is
# NaN-safe (issue 11, `ocpkit.ocp.solvers.sanitize`): each cost term is wrapped in an if_else, which
# CasADi's sparsity takes as nonlinear in the term (v x om pairs); the values are the same.
# Frozen before that change: P1 MS 182, P1 DC 462, P3 MS 262, P1 DC points 540.
GUARDS = [
    ("P1", lambda: MultipleShooting(N=20, integrator="euler"), "ipopt",
     (104, 87, 328, 182), "405d4a50afe793af", "6071811b3a625fb3"),
    ("P1", lambda: MultipleShooting(N=20, integrator="euler"), "fatrop",
     (124, 107, 368, 222), "2c2b8cb2e1ffdd80", "870342e5c28bc6dd"),
    ("P1", lambda: DirectCollocation(N=20, path_at="nodes"), "ipopt",
     (364, 267, 1488, 462), "80539ba8f1e1eb7e", "f1397d3fad4a6361"),
    ("P1", lambda: DirectCollocation(N=20, path_at="nodes"), "fatrop",
     (384, 287, 1528, 542), "93a08a1c8667c7c8", "c7cce0e3f3b915d3"),
    ("P1", lambda: SingleShooting(N=20), "ipopt",
     (44, 27, 613, 989), "3c0c27be0d8d018c", "9562cce2affa0eb2"),
    ("P1", lambda: MultipleShooting(N=20, integrator="rk4"), "sqpmethod",
     (104, 87, 368, 223), "405d4a50afe793af", "6071811b3a625fb3"),
    ("P3", lambda: MultipleShooting(N=20, integrator="euler"), "ipopt",
     (167, 153, 634, 262), "e9a8c815c8a7777b", "59616bcf2ee7e8d9"),
    ("P3", lambda: MultipleShooting(N=20, integrator="euler"), "fatrop",
     (187, 173, 674, 303), "dcd998065c7a9f34", "7ea4f8e51cc23348"),
    ("P3", lambda: DirectCollocation(N=20, path_at="nodes"), "ipopt",
     (607, 513, 2994, 702), "c2953ee1b20454da", "ebe9768e2d57f30d"),
    # The collocation default since item 1: path rows at the 60 collocation points.
    ("P1", lambda: DirectCollocation(N=20), "ipopt",
     (364, 306, 1566, 540), None, "f1397d3fad4a6361"),
    ("P1", lambda: DirectCollocation(N=20), "fatrop",
     (384, 326, 1606, 620), None, "c7cce0e3f3b915d3"),
]


@pytest.mark.parametrize("problem, make, solver, sizes, rows, variables", GUARDS,
                         ids=[f"{g[0]}-{g[1]()!r}-{g[2]}" for g in GUARDS])
def test_nlp_without_new_terms_is_unchanged(problem, make, solver, sizes, rows, variables):
    ocp = {"P1": p1_ocp, "P3": p3_ocp}[problem]()
    nlp = ocp.build(make(), solver)
    s = nlp.sizes()
    assert (s["n_variables"], s["n_constraints"], s["nnz_jacobian"], s["nnz_hessian"]) == sizes
    if rows is not None:
        assert _digest(nlp.maps.row_labels) == rows
    assert _digest(nlp.maps.var_labels) == variables
