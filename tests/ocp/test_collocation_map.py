"""`DirectCollocation` builds every interval with one mapped SX function
(`ocpkit.ocp.transcriptions.collocation_map`): the same NLP, number for number, as the
interval-by-interval build.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench.reference import p1_ocp
from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, FreeTime
from ocpkit.ocp.nlp.builder import NLPBuilder


class _IntervalByInterval(DirectCollocation):
    vectorized = False


def _dae() -> OCP:
    m = Model(["x"], ["u"], ode=lambda x, u, p: [u["u"]], algebraics=["z"],
              alg=lambda x, u, p: [np.exp(1.0) ** x["z"] - x["x"]])
    o = OCP(m, 1.0)
    o.initial_state([1.0])
    o.final_state([2.0])
    o.minimize(running=lambda x, u: u["u"] ** 2 + x["x"] ** 2)
    return o


def _integral_time_and_variable() -> OCP:
    m = Model(states=["x"], controls=["u"], ode=lambda x, u, p: [u["u"] - x["x"]])
    o = OCP(m, FreeTime(guess=2.0))
    k = o.variable("k", guess=1.0, lower=0.0, upper=5.0)
    o.initial_state([0.0])
    E = o.integral(lambda x, u: x["x"] ** 2 + o.t)
    o.subject_to_path(lambda x, u: x["x"] + u["u"] <= 3.0)
    o.minimize(running=lambda x, u: u["u"] ** 2 * k + o.t,
               terminal=lambda xf, tf: (xf["x"] - k) ** 2 + E + tf)
    return o


def _nlp(ocp: OCP, tr: DirectCollocation, stagewise: bool) -> tuple[ca.Function, list]:
    spec = ocp._spec()
    b = NLPBuilder(spec.p)
    X, U, _ = tr.transcribe(spec, b, stagewise=stagewise)
    blocks, cblocks = b.stage_ordered()
    w = ca.vertcat(*[v.sym for v in blocks])
    g = ca.vertcat(*[c.expr for c in cblocks])
    labels = [lab for c in cblocks for lab in c.labels] + [f"{v.stage} {v.label}" for v in blocks]
    bounds = [np.concatenate([getattr(c, a) for c in cblocks]).astype(float)
              for a in ("lb", "ub", "equality")]
    return ca.Function("F", [w, b.p], [b.f, g, ca.vec(X), ca.vec(U)]), labels + bounds


@pytest.mark.parametrize("make", [lambda: p1_ocp(1.0), lambda: p1_ocp(1.0, horizon=20.0), _dae,
                                  _integral_time_and_variable],
                         ids=["p1 free time", "p1 fixed time", "dae", "integral, t, variable"])
@pytest.mark.parametrize("options", [{}, {"controls": "constant"},
                                     {"degree": 2, "scheme": "legendre",
                                      "path_at": "nodes+points"}],
                         ids=["radau 3", "constant controls", "legendre 2"])
@pytest.mark.parametrize("stagewise", [False, True])
def test_mapped_intervals_give_the_same_nlp(make, options, stagewise):
    fa, la = _nlp(make(), DirectCollocation(N=5, **options), stagewise)
    fb, lb = _nlp(make(), _IntervalByInterval(N=5, **options), stagewise)
    # the same rows and variables, in the same order, with the same bounds and flags
    assert la[:-3] == lb[:-3]
    for a, b in zip(la[-3:], lb[-3:]):
        np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(3)
    w = rng.uniform(0.5, 1.5, fa.size1_in(0))
    p = rng.uniform(0.5, 1.5, fa.size1_in(1))
    for a, b in zip(fa(w, p), fb(w, p)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_mapped_intervals_with_a_spline_control_give_the_same_nlp():
    fa, _ = _nlp(p1_ocp(1.0), DirectCollocation(N=5, controls="linear"), False)
    fb, _ = _nlp(p1_ocp(1.0), _IntervalByInterval(N=5, controls="linear"), False)
    w = np.random.default_rng(4).uniform(0.5, 1.5, fa.size1_in(0))
    for a, b in zip(fa(w, [1.0]), fb(w, [1.0])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
