"""The solve path: same optimum as a plain casadi.Opti script, compiled functions, reuse."""

import casadi as ca
import numpy as np
import pytest

from ocpkit._casadi import jit as jitmod
from ocpkit.bench.reference import p1_guess
from ocpkit.ocp import MultipleShooting

from .conftest import build_p1

TIGHT = {"tol": 1e-12}


def plain_opti_p1(N: int, guess_x: np.ndarray, tf0: float, u0) -> tuple[float, np.ndarray]:
    """P1 written directly in casadi.Opti, as a user would without ocpkit."""
    opti = ca.Opti()
    X = opti.variable(3, N + 1)
    U = opti.variable(2, N)
    T = opti.variable()
    h = T / N
    J = 0
    for k in range(N):
        v, om = U[0, k], U[1, k]
        f = ca.vertcat(v * ca.cos(X[2, k]), v * ca.sin(X[2, k]), om)
        opti.subject_to(X[:, k + 1] == X[:, k] + h * f)
        J += (1.0 + v**2 + om**2) * h
    for k in range(N + 1):
        opti.subject_to((X[0, k] - 2.5) ** 2 + (X[1, k] - 2.5) ** 2 >= 0.4**2)
    opti.subject_to(X[:, 0] == ca.DM([0, 0, np.pi / 2]))
    opti.subject_to(X[:, N] == ca.DM([5, 5, np.pi / 2]))
    opti.subject_to(opti.bounded(0.01, U[0, :], 0.5))
    opti.subject_to(opti.bounded(-1, U[1, :], 1))
    opti.subject_to(T >= 0)
    opti.minimize(J)
    opti.set_initial(X, guess_x.T)
    opti.set_initial(U, np.tile(np.reshape(u0, (2, 1)), (1, N)))
    opti.set_initial(T, tf0)
    opti.solver("ipopt", {"expand": True, "print_time": False},
                {"print_level": 0, "sb": "yes", "tol": 1e-12})
    sol = opti.solve()
    return float(sol.value(J)), np.asarray(sol.value(X)).T


def test_same_optimum_as_plain_opti_to_1e8():
    N = 50
    ocp = build_p1(1.0)
    g = p1_guess("right")
    tau = np.linspace(0, 1, N + 1)
    gx = np.array([g["x"](s * g["tf"]) for s in tau])
    u0 = [0.255, 0.0]
    sol = ocp.solve(MultipleShooting(N=N, integrator="euler"),
                    guess={"x": gx, "u": u0, "tf": g["tf"]},
                    solver_options=TIGHT)
    J, X = plain_opti_p1(N, gx, g["tf"], u0)
    assert sol.cost == pytest.approx(J, rel=1e-8)
    np.testing.assert_allclose(sol.x, X, atol=1e-7)


def test_resolve_reuses_the_built_solver_and_is_reproducible(p1):
    tr = MultipleShooting(N=30, integrator="euler")
    a = p1.solve(tr)
    nlp = p1.build(tr)
    b = p1.solve(tr)
    assert p1.build(tr) is nlp and nlp.n_solves == 2
    np.testing.assert_array_equal(a.x, b.x)
    assert b.stats.build_time == 0.0


@pytest.mark.skipif(jitmod.find_compiler() is None, reason="no C compiler")
def test_jit_gives_the_same_optimum(tmp_path, monkeypatch):
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(tmp_path))
    ocp = build_p1(1.0)
    tr = MultipleShooting(N=10, integrator="euler")
    plain = ocp.solve(tr)
    compiled = ocp.solve(tr, jit=True)
    assert compiled.success
    assert compiled.cost == pytest.approx(plain.cost, rel=1e-10)
    np.testing.assert_allclose(compiled.x, plain.x, atol=1e-9)
    libraries = list(tmp_path.glob("*.so"))
    assert len(libraries) == 1
    # A new OCP object (a new process, say) finds the library in the cache.
    stamp = libraries[0].stat().st_mtime_ns
    again = build_p1(1.0).solve(tr, jit=True)
    assert again.cost == pytest.approx(plain.cost, rel=1e-10)
    assert libraries[0].stat().st_mtime_ns == stamp and len(list(tmp_path.glob("*.so"))) == 1


def test_jit_without_compiler_warns_and_falls_back(monkeypatch):
    monkeypatch.setattr(jitmod, "find_compiler", lambda: None)
    ocp = build_p1(1.0)
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        sol = ocp.solve(MultipleShooting(N=10, integrator="euler"), jit=True)
    assert sol.success and sol.cost == pytest.approx(ocp.solve(MultipleShooting(N=10,
                                                                                integrator="euler")).cost)
