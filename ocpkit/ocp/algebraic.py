"""The algebraic states of a DAE plan at its nodes."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._validation import check_name
from ..errors import OCPDefinitionError
from .resimulate import _model_parameters

if TYPE_CHECKING:
    from .solution import Solution

__all__ = ["algebraic_at_nodes"]


def algebraic_at_nodes(sol: "Solution", name: str) -> NDArray[np.float64]:
    """Algebraic state `name` at the nodes, shape (N+1,): the root of the algebraic
    equations at each node's state and control (Newton's method from 0), with the model
    parameters the plan was solved with."""
    model = sol.model
    if model is None or not getattr(model, "nz", 0):
        raise OCPDefinitionError(
            "`sol.algebraic` needs a solution of a DAE model (with `algebraics`)")
    i = check_name(name, model.algebraic_names, "algebraic state")
    pm, _ = _model_parameters(sol)
    u = np.asarray(sol.u_at(sol.t), dtype=float)
    if u.shape != (model.nu, sol.t.size):  # `u_at` time-major: (K, nu)
        u = u.reshape(sol.t.size, model.nu).T
    Z = model.z_of.map(sol.t.size)(sol.x.T, u, pm, np.zeros((model.nd, 1)))
    return np.asarray(Z, dtype=float).reshape(model.nz, -1)[i].copy()
