"""One default integrator for the shooting transcriptions, everywhere (issue 24): RK4 in
`MultipleShooting`, `SingleShooting`, the bench's method specs and ``ocpkit solve``.
"""

from __future__ import annotations

import pytest

from ocpkit.bench.specs import METHODS, make_transcription
from ocpkit.cli import _spec
from ocpkit.ocp import MultipleShooting, SingleShooting
from tests._cartpole import swing_up


def test_the_default_is_rk4_in_the_transcriptions_the_bench_and_the_cli():
    assert MultipleShooting(N=5).integrator == "rk4"
    assert SingleShooting(N=5).integrator == "rk4"
    assert METHODS["ms"][1]["integrator"] == "rk4" and METHODS["ss"][1]["integrator"] == "rk4"
    assert make_transcription({"method": "ms", "N": 5}).integrator == "rk4"
    assert make_transcription(_spec("ms", 5, None, 3, "radau")).integrator == "rk4"
    assert "integrator='rk4'" in repr(MultipleShooting(N=5))


def test_rk4_is_the_more_accurate_at_equal_N():
    # The cart-pole swing-up at N = 50: RK4's plan misses its final state by 0.009 when
    # re-simulated; Euler's (unstable pole dynamics) by more than 1.
    default = swing_up().solve(MultipleShooting(N=50))
    euler = swing_up().solve(MultipleShooting(N=50, integrator="euler"))
    assert default.success and euler.success
    assert default.verdict.final_error == pytest.approx(0.0091, abs=5e-4)
    assert euler.verdict.final_error > 100 * default.verdict.final_error
