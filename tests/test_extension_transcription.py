"""A transcription from outside the package: the `Transcription` contract is enough.

`Heun` is multiple shooting with Heun's method (explicit trapezoid, order 2), written here
against the contract alone: the hook `_transcribe`, its `interpolant` (its own step) and the
base class's defaults for the rest (order 2, `with_mesh`, no degree). It is named for the
benchmarks in a registry built for this test only (the built-in one is not changed). It
solves reference problem P1 through `OCP.solve`, and `x_at`, `u_at` and `refine=` follow it.
"""

import casadi as ca
import numpy as np
import pytest

from ocpkit.bench import make_transcription, method_label, parse_method
from ocpkit.bench.reference import p1_guess, p1_ocp
from ocpkit.errors import OCPDefinitionError
from ocpkit.ocp import MultipleShooting, Transcription
from ocpkit.ocp.nlp.builder import PRIO_DYNAMICS
from ocpkit.ocp.transcriptions import TRANSCRIPTIONS, Interpolant, Method, transcriptions


class Heun(Transcription):
    """States at the nodes and piecewise-constant controls; one Heun step per interval."""

    name = "heun"

    def interval_step(self, spec):
        """``Phi(x, u, h, t0, p, v) -> (x_next, q)``: one Heun step of states and quadratures."""
        nx = spec.model.nx
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u", spec.model.nu)
        h, t0, p, v = ca.SX.sym("h"), ca.SX.sym("t0"), spec.p, spec.v

        def f(z, t):
            return ca.vertcat(spec.dynamics(z, u, p, v), spec.quadrature(z, u, t, p, v))

        k1 = f(x, t0)
        k2 = f(x + h * k1[:nx], t0 + h)
        inc = 0.5 * h * (k1 + k2)
        return ca.Function("heun", [x, u, h, t0, p, v], [x + inc[:nx], inc[nx:]])

    def interpolant(self, nlp):
        return Interpolant(step=self.interval_step)

    def _transcribe(self, spec, nlp, Ts, gl):
        model, N, tau = spec.model, self.N, self.tau
        hs = self.step_lengths(spec, Ts)
        phi = self.interval_step(spec)
        xs = [nlp.variable(model.nx, "x", k, tau=tau[k], label="state", node=k)
              for k in range(N + 1)]
        us = [nlp.variable(model.nu, "u", k, tau=tau[k], label="control", node=k)
              for k in range(N)]
        J, Q = 0, []
        for k in range(N):
            x_next, q = phi(xs[k], us[k], hs[k], gl.t(k), nlp.p, gl.v(k))
            nlp.constrain(xs[k + 1] - x_next, 0.0, 0.0, stage=k, prio=PRIO_DYNAMICS,
                          labels=[f"continuity of {n} at interval {k}" for n in model.state_names])
            J, Q = J + q[0], Q + [q[1:]]
        return ca.horzcat(*xs), ca.horzcat(*us), J, (Q if spec.nE else None)


def heun_step(x, u, h):
    """One Heun step of the unicycle ``(v cos th, v sin th, om)``, in numpy (independent of
    the transcription's CasADi function).
    """
    def f(z):
        return np.array([u[0] * np.cos(z[2]), u[0] * np.sin(z[2]), u[1]])

    k1 = f(x)
    return x + 0.5 * h * (k1 + f(x + h * k1))


@pytest.fixture(scope="module")
def solved():
    """P1 by Heun and by multiple shooting with RK4 on the same meshes (N = 20 and 40)."""
    ocp = p1_ocp()
    return {N: (ocp.solve(Heun(N), guess=p1_guess()),
                ocp.solve(MultipleShooting(N, integrator="rk4"), guess=p1_guess()))
            for N in (20, 40)}


def test_heun_solves_p1_at_its_order(solved):
    for heun, rk4 in solved.values():
        assert heun.success and rk4.success
    # Both discretize the same continuous problem (path constraints at the same nodes);
    # Heun's global error is O(h^2), RK4's O(h^4) smaller: the gap in the optimum is
    # Heun's error and must shrink 4-fold when N doubles (measured: 4.02 in cost).
    gap = {N: abs(h.cost - r.cost) for N, (h, r) in solved.items()}
    assert gap[20] / gap[40] == pytest.approx(4.0, abs=0.5)
    heun, rk4 = solved[40]
    assert heun.cost == pytest.approx(rk4.cost, rel=1e-3)  # 4e-4 measured: C h^2, h = tf / 40
    assert heun.tf == pytest.approx(rk4.tf, rel=1e-3)
    # The spec's 14.6520 is forward Euler's optimum at N = 50, O(h) above the continuous
    # one (about 14.61): 0.05 is that error's size.
    assert abs(heun.tf - 14.6520) < 0.05


def test_sampling_follows_heuns_own_step(solved):
    sol = solved[40][0]
    # The nodes that start an interval: their values, exactly; tf closes the last interval,
    # so there the step's end (x_N up to the continuity tolerance, checked below).
    assert np.array_equal(sol.x_at(sol.t[:-1]), sol.x[:-1])
    np.testing.assert_allclose(sol.x_at(sol.tf), sol.x[-1], rtol=0, atol=1e-7)
    k = np.arange(sol.N)
    h = np.diff(sol.t)
    for s in (0.25, 0.5, 0.9):
        t = sol.t[:-1] + s * h
        want = np.array([heun_step(sol.x[i], sol.u[i], s * h[i]) for i in k])
        np.testing.assert_allclose(sol.x_at(t), want, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(sol.u_at(t), sol.u)  # piecewise constant
    # The whole step lands on the next node (continuity holds to IPOPT's tolerance).
    ends = np.array([heun_step(sol.x[i], sol.u[i], h[i]) for i in k])
    np.testing.assert_allclose(ends, sol.x[1:], rtol=0, atol=1e-7)


def test_refinement_with_heun():
    sol = p1_ocp().solve(Heun(20), guess=p1_guess(), refine=1e-3)
    history = sol.stats.mesh_history
    assert sol.success, sol.message
    assert history[0]["N"] == 20 and sol.N > 20 and len(history) >= 2
    assert history[0]["max_error"] > 1e-3 >= history[-1]["max_error"]
    assert [r["degree"] for r in history] == [None] * len(history)
    assert sol.stats.transcription == f"Heun(N={sol.N})"  # every round a Heun, on a new mesh
    assert abs(sol.tf - 14.6520) < 0.05


def test_heun_has_no_degree():
    assert Heun(5).degree is None and Heun(5).error_order == 2
    with pytest.raises(OCPDefinitionError, match="`degree`"):
        Heun(5).with_degree(3)
    moved = Heun(5).with_mesh([1.0, 1.0, 2.0])
    assert moved.N == 3 and np.allclose(moved.mesh, [0.25, 0.25, 0.5])
    assert moved.method_key() == Heun(7).method_key() == ("Heun",)


def test_a_registry_with_heun_names_it_for_the_benchmarks():
    methods = transcriptions({"heun": Method(Heun)})
    assert "heun" not in TRANSCRIPTIONS  # the built-in table is not changed
    assert parse_method("heun", methods) == {"method": "heun"}
    tr = make_transcription({"method": "heun", "N": 12}, methods)
    assert isinstance(tr, Heun) and tr.N == 12
    assert method_label({"method": "heun", "N": 12}, methods) == "heun"
    with pytest.raises(ValueError, match="`method`"):
        make_transcription({"method": "heun", "N": 12})  # not in the built-in registry
