"""Path constraints between the nodes of a shooting interval: at its integrator substeps.

``subject_to_path(f, at="substeps")`` holds ``f`` at the nodes and, inside each interval of
a fixed-step shooting transcription with ``substeps >= 2``, at the states after each of the
first ``substeps - 1`` steps (with the control of that time), the same states the
integrator steps through; the collocation points play that part in `DirectCollocation`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError
from ..nlp.builder import PRIO_PATH
from ..statement.spec import ProblemSpec
from .intervals import interval_function

__all__ = ["check_substeps", "constrain_substeps"]


def check_substeps(tr, spec: ProblemSpec) -> None:
    """Refuse ``at="substeps"`` where a shooting transcription has no point between nodes."""
    if not spec.path_substeps:
        return
    name = type(tr).__name__
    if tr.integrator == "cvodes":
        raise OCPDefinitionError(
            f"`at='substeps'` needs a fixed-step integrator: {name}(integrator='cvodes') "
            "chooses its own steps, which the NLP never sees; use integrator='rk4' or "
            "'euler' with substeps >= 2, or DirectCollocation")
    if tr.substeps < 2:
        raise OCPDefinitionError(
            f"`at='substeps'` needs substeps >= 2: {name}(substeps={tr.substeps}) has no "
            "integrator point between its nodes, so the constraint would hold at the nodes "
            "only; give substeps=4, say")
    if spec.nz:
        raise OCPDefinitionError(
            f"`at='substeps'` cannot hold with a DAE in {name}: its stages' algebraic states "
            "are not the substeps' states; use DirectCollocation")


def constrain_substeps(tr, spec: ProblemSpec, nlp, X, hs: list, gl, control) -> None:
    """Rows of the ``at="substeps"`` path constraints at the interior substeps.

    Parameters
    ----------
    tr : MultipleShooting or SingleShooting
        The transcription: its integrator, substeps and ``N``.
    spec : ProblemSpec
        The problem, with its ``at="substeps"`` path constraint rows.
    nlp : NLPBuilder
        Where the rows are added.
    X : SX or MX, shape (nx, N+1)
        The node states.
    hs : list of N
        The interval lengths.
    gl : Globals
        The design variables and times of each stage.
    control : callable
        ``control(k)``: the control of interval k, shape (nu, 1) (piecewise constant), or
        ``(Uk, roots, shaped)`` for a shaped control: its values at `roots` and
        ``shaped(j)`` the shaped interval function that integrates ``j`` substeps.
    """
    if not spec.path_substeps:
        return
    rows = list(spec.path_substeps)
    S, N = tr.substeps, tr.N
    lb, ub, eq = spec.path_lb[rows], spec.path_ub[rows], spec.path_eq[rows]
    one = interval_function(spec, tr.integrator, 1)
    for k in range(N):
        h, t0, v = hs[k], gl.t(k), gl.v(k)
        ck = control(k)
        x = X[:, k]
        for j in range(1, S):
            frac = j / S
            if isinstance(ck, tuple):  # shaped: the first j substeps, the control at s = j/S
                Uk, roots, shaped = ck
                x = shaped(j)(X[:, k], ca.vec(Uk), h, t0, nlp.p, v, frac)[0]
                ell = [np.prod([(frac - rm) / (rj - rm) for m, rm in enumerate(roots) if m != i])
                       for i, rj in enumerate(roots)]
                u = ca.mtimes(Uk, ca.DM(ell))
            else:
                x = one(x, ck, h / S, t0 + (j - 1) * h / S if spec.uses_time else 0.0,
                        nlp.p, v)[0]
                u = ck
            t = t0 + frac * h if spec.uses_time else 0.0
            assert spec.path is not None  # `rows` are rows of it
            g = spec.path(x, u, t, nlp.p, v)[rows]
            nlp.constrain(g, lb, ub, equality=eq, stage=k, prio=PRIO_PATH,
                          labels=[f"path constraint {i} at interval {k}, substep {j}"
                                  for i in rows])
