"""Warm starts of a `Trajectory` from another mesh or transcription.

A later phase of a `TrajectorySolution` lives on ``[t0, t0 + tf]`` (physical time); its
guess is placed from the phase's start. Checked with ``max_iter=0`` (the returned iterate
is the start point): every phase's node states are the guess's own samples there (collocation: its
polynomials; shooting: lines between its nodes).
"""

import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting, Trajectory

DI = Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]],
           control_bounds={"u": (-1.0, 1.0)}, name="di")


def two_phases() -> Trajectory:
    a = OCP(DI, FreeTime(1.0))
    a.initial_state([0.0, 0.0])
    a.final_state(x=0.5)
    a.minimize(terminal=lambda xf, tf: tf)
    b = OCP(DI, FreeTime(1.3))
    b.final_state([1.0, 0.0])
    b.minimize(terminal=lambda xf, tf: tf)
    return Trajectory([a, b])


FIRST = {"dc": lambda: DirectCollocation(N=10),
         "ms": lambda: MultipleShooting(N=10, integrator="rk4")}
SECOND = {"dc": lambda: DirectCollocation(N=15),
          "ms": lambda: MultipleShooting(N=15, integrator="rk4"),
          "mixed": lambda: [MultipleShooting(N=7, integrator="rk4"), DirectCollocation(N=12)]}


@pytest.mark.parametrize("first", list(FIRST))
@pytest.mark.parametrize("second", list(SECOND))
@pytest.mark.parametrize("as_list", [False, True], ids=["trajectory", "phase-list"])
def test_a_trajectory_warm_starts_another_mesh(first, second, as_list):
    s1 = two_phases().solve(FIRST[first]())
    assert s1.success and s1.tf == pytest.approx(2.0, abs=1e-6)
    guess = list(s1.phases) if as_list else s1
    start = two_phases().solve(SECOND[second](), solver_options={"max_iter": 0}, guess=guess)
    for p_new, p_old in zip(start.phases, s1.phases):
        assert p_new.t[0] == pytest.approx(p_old.t[0], abs=1e-12)
        assert p_new.tf == pytest.approx(p_old.tf, abs=1e-12)
        if first == "dc":  # the collocation polynomials
            expected = p_old.x_at(p_new.t)
        else:  # shooting: straight lines between the guess's nodes
            expected = np.stack([np.interp(p_new.t, p_old.t, p_old.x[:, i]) for i in range(2)],
                                axis=1)
        np.testing.assert_allclose(p_new.x, expected, atol=1e-12)
    warm = two_phases().solve(SECOND[second](), guess=guess)
    assert warm.success and warm.tf == pytest.approx(2.0, abs=1e-6)
