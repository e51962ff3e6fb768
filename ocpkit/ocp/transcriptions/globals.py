"""Quantities that are not stage-local: design variables, the initial state seen at the end,
integrals, and the time at each node.

For a solver that needs a stage-wise NLP (fatrop), a global is carried from stage to stage
as a state with identity dynamics (``v_{k+1} = v_k``, ``x0c_{k+1} = x0c_k`` with
``x0c_0 = x_0``) or as an accumulating one (``E_{k+1} = E_k + q_k`` with ``E_0 = 0``), as
the free final time already was; every row then couples adjacent stages only. Otherwise a
design variable is one variable, ``x0`` is the first node's state and an integral the sum of
the interval quadratures.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..nlp.builder import PRIO_DYNAMICS, PRIO_INITIAL, PRIO_TIME, NLPBuilder

__all__ = ["Globals", "fill_start", "variable_values"]

X0_COPY = "initial state copy"
INTEGRAL = "integral"


class Globals:
    """The globals of one transcription: declared before the hook, closed after it.

    Parameters
    ----------
    tau : ndarray, shape (N+1,)
        Node positions in [0, 1].
    spec : ProblemSpec
    nlp : NLPBuilder
    Ts : list
        The final time at each node (SX), or None for a fixed horizon.
    stagewise : bool
    """

    def __init__(self, tau: np.ndarray, spec, nlp: NLPBuilder, Ts: list, stagewise: bool) -> None:
        N = len(tau) - 1
        self.N, self.tau, self.spec, self.Ts, self.stagewise = N, tau, spec, Ts, stagewise
        nv, nx, nE = int(spec.v.numel()), spec.model.nx, spec.nE
        self.nv, self.nE = nv, nE
        self.t0 = nlp.t0  # a start time (`NLPBuilder.t0`: an MPC's, a phase's) or None
        if nv and stagewise:
            self.vs = [nlp.variable(nv, "v", k, tau=tau[k], label="design variable", node=k,
                                    prio=PRIO_TIME) for k in range(N + 1)]
        elif nv:
            V = nlp.variable(nv, "v", 0, label="design variable", prio=PRIO_TIME)
            self.vs = [V] * (N + 1)
        else:
            self.vs = [nlp.sym(0, 1)] * (N + 1)
        self.x0c = self.Es = None
        if stagewise and spec.uses_x0:
            self.x0c = [nlp.variable(nx, "c", k, tau=tau[k], label=X0_COPY, node=k,
                                     prio=PRIO_TIME) for k in range(N + 1)]
        if stagewise and nE:
            self.Es = [nlp.variable(nE, "c", k, tau=tau[k], label=INTEGRAL, node=k,
                                    prio=PRIO_TIME) for k in range(N + 1)]

    # -- what the hooks read --------------------------------------------------------------
    def v(self, k: int):
        """The design variables as seen at stage `k`, shape (nv, 1)."""
        return self.vs[k]

    def V(self, stages: range):
        """The design variables of `stages` side by side (one column if they are shared)."""
        if self.vs[0] is self.vs[-1]:
            return self.vs[0]
        return ca.horzcat(*[self.vs[k] for k in stages])

    def t(self, k: int):
        """The time at node `k`: ``t0 + tau_k tf`` (``t0`` a phase's start time, else 0; a
        float for a fixed horizon; 0 when no term reads the time, so that nothing is built
        for it).
        """
        if not self.spec.uses_time:
            return 0.0
        if self.Ts[0] is None:
            local = float(self.spec.tf_fixed) * float(self.tau[k])
        else:
            local = self.Ts[k] * float(self.tau[k])
        return local if self.t0 is None else self.t0 + local

    def T(self, stages: range):
        """Node times of `stages` as a row (DM for a fixed horizon or when unused)."""
        ks = list(stages)
        if not self.spec.uses_time:
            return ca.DM.zeros(1, len(ks))
        if self.t0 is not None:
            return ca.horzcat(*[self.t(k) for k in ks])
        if self.Ts[0] is None:
            return ca.DM([self.t(k) for k in ks]).T
        if self.Ts[0] is self.Ts[-1]:  # one final time: one product
            return self.Ts[0] * ca.DM(self.tau[ks]).T
        return ca.horzcat(*[self.t(k) for k in ks])

    # -- after the hook -------------------------------------------------------------------
    def close(self, nlp: NLPBuilder, X, Q: list | None) -> tuple:
        """Rows that carry the globals; returns ``(x0, E, v)`` as seen at the last stage.

        Parameters
        ----------
        nlp : NLPBuilder
            The builder the rows go into.
        X : SX or MX, shape (nx, N+1)
            The node states.
        Q : list of N column vectors (nE, 1), or None
            Each interval's quadrature of the integrands.
        """
        N = self.N
        if self.nv and self.stagewise:
            for k in range(N):
                nlp.constrain(self.vs[k + 1] - self.vs[k], 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                              labels=[f"design variable continuity {i} at interval {k}"
                                      for i in range(self.nv)])
        if self.x0c is not None:
            nx = self.spec.model.nx
            for k in range(N):
                nlp.constrain(self.x0c[k + 1] - self.x0c[k], 0.0, 0.0, stage=k,
                              prio=PRIO_DYNAMICS,
                              labels=[f"initial state copy continuity {i} at interval {k}"
                                      for i in range(nx)])
            nlp.constrain(self.x0c[0] - X[:, 0], 0.0, 0.0, stage=0, prio=PRIO_INITIAL,
                          labels=[f"initial state copy {i}" for i in range(nx)])
            nlp.carried.extend((c, X[:, 0]) for c in self.x0c)
            x0 = self.x0c[N]
        else:
            x0 = X[:, 0]
        quad = Q if Q is not None else []  # None only without integrals (nE = 0)
        if not self.nE:
            E = nlp.sym(0, 1)
        elif self.Es is not None:
            for k in range(N):
                nlp.constrain(self.Es[k + 1] - self.Es[k] - quad[k], 0.0, 0.0, stage=k,
                              prio=PRIO_DYNAMICS,
                              labels=[f"integral {i} at interval {k}" for i in range(self.nE)])
            nlp.constrain(self.Es[0], 0.0, 0.0, stage=0, prio=PRIO_INITIAL,
                          labels=[f"integral {i} at the start" for i in range(self.nE)])
            acc = ca.DM.zeros(self.nE)
            for k in range(N + 1):  # the running sums, as start values
                nlp.carried.append((self.Es[k], acc))
                if k < N:
                    acc = acc + quad[k]
            E = self.Es[N]
        else:
            E = sum(quad[1:], quad[0])
        return x0, E, self.vs[N]


def fill_start(nlp, w0: np.ndarray, v_guess: np.ndarray, pv: np.ndarray) -> None:
    """Place the globals' guesses in `w0`: the design variables', then the carried copies
    computed from the rest of the guess (x0 copies: the first state; integrals: the running
    sums of the interval quadratures along the guess).
    """
    for start, n, _label, _node, kind in nlp.maps.var_labels:
        if kind == "v":
            w0[start:start + n] = v_guess
    if nlp.carried is not None:
        idx, fn = nlp.carried
        w0[idx] = np.asarray(fn(w0, pv), dtype=float).ravel()


def variable_values(nlp, w: np.ndarray) -> dict[str, np.ndarray]:
    """The design variables' values in `w` by name, shape (n,) each."""
    layout = nlp.spec.variable_layout if nlp.spec is not None else ()
    if not layout:
        return {}
    idx = nlp.maps.v_idx[0]
    out, i = {}, 0
    for name, n in layout:
        out[name] = np.asarray(w[idx[i:i + n]], dtype=float).copy()
        i += n
    return out
