"""`nan_hazard`: which NLPs can meet a NaN or inf in their constraints or derivatives at
finite variables (those keep fatrop's watchdog), checked against evaluation: a cleared NLP's
values and derivatives are finite at every drawn point, and each flagged operation has a
point where it is not.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench import problems
from ocpkit.ocp import DirectCollocation, MultipleShooting
from ocpkit.ocp.nlp import built
from ocpkit.ocp.solvers.hazard import _clear_by_operations, _value_pass, nan_hazard

W = ca.SX.sym("w", 2)
P = ca.SX.sym("p")
x, y = W[0], W[1]
NONE = ca.SX(0, 1)

#: (name, cost, constraints, what nan_hazard says: None or a regex)
CASES = [
    ("polynomial and trig", x**3 * ca.sin(y) + y**2, ca.vertcat(x * y - ca.cos(x), x**4), None),
    ("division by a parameter", x / P, ca.vertcat(y / P + x), None),
    ("if_else of finite branches", x**2, ca.if_else(x > 0, y, -y), None),
    ("fmin, fabs", x**2, ca.vertcat(ca.fmin(x, y**2), ca.fabs(x) * y), None),
    ("exp in the cost", ca.exp(x) * y, NONE, None),
    ("x**2.5 in the cost", x**2.5, NONE, None),
    ("floor", x**2, ca.floor(x) * y, None),
    ("sqrt", x**2, ca.sqrt(x), r"^sqrt$"),
    ("sqrt in the cost", ca.sqrt(x**2 + y**2), NONE, r"^sqrt$"),
    ("acos", x**2, ca.acos(x), r"^acos$"),
    ("atan2", x**2, ca.atan2(y, x), r"^atan2$"),
    ("x**1.5", x**1.5, NONE, r"x\*\*1\.5"),
    ("x**y", x**y, NONE, r"varying exponent"),
    ("log in a constraint", x**2, ca.log(x), r"^log \(its derivatives overflow near 0"),
    ("log in the cost", ca.log(x) + y**2, ca.vertcat(x + y), r"^log \(its derivatives"),
    ("division by a variable", x**2, y / x, r"^div \(its derivatives overflow"),
    ("x**-2", x**-2 + y**2, NONE, r"^inv|x\*\*-2"),
    ("exp in a constraint", x**2, ca.exp(x), r"^exp in a constraint$"),
    ("sigmoid", x**2, 1 / (1 + ca.exp(-x)), r"^inv \(its derivatives"),
    ("sigmoid in the cost", 1 / (1 + ca.exp(-x)), NONE, r"^inv \(its derivatives"),
    ("tanh(exp(x))", ca.tanh(ca.exp(x)), NONE, r"^tanh of a value that can be NaN or inf \(exp\)"),
    ("tanh(1/x) in the cost", ca.tanh(1 / x), NONE, r"^inv \(its derivatives"),
    ("if_else with a log branch", ca.if_else(x > 0, ca.log(x), 0), NONE, r"^log \(its"),
    ("if_else with an exp branch", ca.if_else(x < 700, ca.exp(x) * y, y), NONE, None),
]


@pytest.mark.parametrize("name, f, g, expected", CASES, ids=[c[0] for c in CASES])
def test_what_nan_hazard_says(name, f, g, expected):
    reason = nan_hazard(W, P, f, g)
    if expected is None:
        assert reason is None
    else:
        assert reason is not None and __import__("re").search(expected, reason), reason


def _derivatives(f, g):
    lam = ca.SX.sym("lam", g.numel())
    lag = f + (ca.dot(lam, g) if g.numel() else 0)
    H, _ = ca.hessian(lag, W)
    outs = [f, g, ca.gradient(f, W), ca.jacobian(g, W), H]
    return ca.Function("d", [W, P, lam], outs), g.numel()


@pytest.mark.parametrize("name, f, g, expected", [c for c in CASES if c[3] is None],
                         ids=[c[0] for c in CASES if c[3] is None])
def test_a_cleared_nlp_has_finite_derivatives_wherever_its_values_are_finite(name, f, g,
                                                                              expected):
    fun, ng = _derivatives(f, g)
    rng = np.random.default_rng(7)
    points = np.vstack([rng.standard_normal((300, 2)) * 10.0 ** rng.integers(-8, 7, (300, 1)),
                        [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [-1.0, 0.0], [1e-300, -1e-300]]])
    checked = 0
    for w in points:
        vf, vg, *ders = (np.asarray(v, dtype=float) for v in fun(w, 0.5, np.ones(ng)))
        assert np.all(np.isfinite(vg)), (w, vg)  # no constraint can be NaN or inf
        if np.isfinite(vf):  # a non-finite cost is rejected in the line search
            assert all(np.all(np.isfinite(d)) for d in ders), (w, ders)
            checked += 1
    assert checked > 100  # x**2.5 is NaN below 0: half the points


# (name, a point where the values are finite but a derivative (or a constraint) is not)
WITNESSES = {"sqrt": [0.0, 1.0], "sqrt in the cost": [0.0, 0.0], "acos": [1.0, 0.0],
             "atan2": [0.0, 0.0], "x**1.5": [0.0, 1.0], "x**y": [0.0, 1.0],
             "log in a constraint": [-1.0, 0.0], "division by a variable": [0.0, 1.0],
             "exp in a constraint": [1000.0, 0.0], "sigmoid": [-1000.0, 0.0],
             "tanh(1/x) in the cost": [0.0, 0.0], "if_else with a log branch": [1e-300, 0.0],
             "log in the cost": [1e-300, 0.0], "x**-2": [1e-120, 0.0],
             "sigmoid in the cost": [-1000.0, 0.0], "tanh(exp(x))": [1000.0, 0.0]}


@pytest.mark.parametrize("name, f, g, expected", [c for c in CASES if c[3] is not None],
                         ids=[c[0] for c in CASES if c[3] is not None])
def test_each_flagged_nlp_has_a_point_where_it_matters(name, f, g, expected):
    fun, ng = _derivatives(f, g)
    with np.errstate(all="ignore"):
        vf, vg, *ders = (np.asarray(v, dtype=float) for v in fun(WITNESSES[name], 0.5,
                                                                 np.ones(ng)))
    assert np.isfinite(vf)
    assert not np.all(np.isfinite(vg)) or not all(np.all(np.isfinite(d)) for d in ders)


@pytest.mark.parametrize("name, transcription", [
    ("p1-alpha1", MultipleShooting(N=20)), ("p1-alpha1", DirectCollocation(N=10)),
    ("p3-plan", MultipleShooting(N=20)), ("isoperimetric", MultipleShooting(N=10)),
])
def test_the_reference_problems(name, transcription):
    nlp = problems()[name].build().build(transcription, solver="fatrop")
    expected = "sqrt" if name == "isoperimetric" else None  # its arc length
    assert nlp.watchdog_reason() == expected


def test_a_cleared_fatrop_solve_forks_nothing(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("a cleared NLP must not fork")

    monkeypatch.setattr(built, "guarded_call", forbidden)
    ocp = problems()["p1-alpha1"].build()
    sol = ocp.solve(MultipleShooting(N=20), solver="fatrop")
    assert sol.success and np.isfinite(sol.cost)


#: Graphs of harmless operations only, with their constants: finite (cleared without the
#: value pass) and not (the pass decides).
SHORTCUT = [
    ("sums, products, sin", x * y + ca.sin(x) - 3.0 * y, ca.vertcat(x * x, ca.cos(y) * x), True),
    ("if_else, floor", x * x, ca.vertcat(ca.if_else(x > 0, y, -y), ca.floor(x) * y), True),
    ("an inf constant", x * x, ca.vertcat(x + ca.inf * y), False),
    ("a NaN constant", x * x, ca.vertcat(float("nan") * y - x), False),
]


@pytest.mark.parametrize("name, f, g, clear", SHORTCUT, ids=[c[0] for c in SHORTCUT])
def test_the_operations_shortcut_clears_only_what_the_value_pass_clears(name, f, g, clear):
    fun = ca.Function("hazard", [W, P], [f, g], {"allow_free": True})
    ops = [fun.instruction_id(k) for k in range(fun.n_instructions())]
    assert _clear_by_operations(fun, ops) is clear
    full = _value_pass(fun, ops)[0]
    assert nan_hazard(W, P, f, g) == full
    assert (full is None) if clear else (full is not None and "constant" in full)


@pytest.mark.parametrize("name, f, g, expected", CASES, ids=[c[0] for c in CASES])
def test_nan_hazard_says_what_the_value_pass_says(name, f, g, expected):
    fun = ca.Function("hazard", [W, P], [f, g], {"allow_free": True})
    ops = [fun.instruction_id(k) for k in range(fun.n_instructions())]
    assert nan_hazard(W, P, f, g) == _value_pass(fun, ops)[0]


def test_nan_hazards_names_a_cost_that_can_overflow_from_the_same_pass():
    from ocpkit.ocp.solvers.hazard import nan_hazards

    w = ca.SX.sym("w", 2)
    p = ca.SX.sym("p")
    g = ca.vertcat(w[0] ** 2, w[0] * w[1])
    assert nan_hazards(w, p, ca.exp(w[1]), g) == (None, "exp in the cost")
    assert nan_hazards(w, p, w[0] * w[1] + ca.sin(w[0]), g) == (None, None)
    # a constraint's hazard comes first; the cost is then not looked at
    first, cost = nan_hazards(w, p, ca.exp(w[1]), ca.vertcat(ca.sqrt(w[0])))
    assert first is not None and cost is None
    # and the values agree with evaluation: exp(w1) overflows at finite w1
    assert not np.isfinite(float(ca.Function("f", [w], [ca.exp(w[1])])([0.0, 1000.0])))
