"""The benchmark baselines (benchmarks/_baselines.py) reach the spec's P1 optimum.

P1, alpha = 1, N = 50, Euler: tf = 14.6520 (right passage) or 14.5959 (left passage), from
../shared/spec/homework-problems.md. Each baseline must land on one of them within 0.1%.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

_BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
TF_RIGHT, TF_LEFT = 14.6520, 14.5959
COST = {TF_RIGHT: 19.07290, TF_LEFT: 18.96773}


def _load(name: str) -> ModuleType:
    qualified = f"ocpkit_benchmarks_{name.lstrip('_')}"
    if qualified in sys.modules:
        return sys.modules[qualified]
    spec = importlib.util.spec_from_file_location(qualified, _BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[qualified] = module
    spec.loader.exec_module(module)
    return module


B = _load("_baselines")
T = _load("_timing")


def _check_p1(result) -> None:
    """tf and cost on one of the two published optima; constraints hold."""
    ref = min((TF_RIGHT, TF_LEFT), key=lambda tf: abs(tf - result.tf))
    assert result.tf == pytest.approx(ref, rel=1e-3)
    assert result.cost == pytest.approx(COST[ref], rel=1e-3)
    assert result.x.shape == (51, 3) and result.u.shape == (50, 2)
    np.testing.assert_allclose(result.x[0], B.P1.x0, atol=1e-6)
    np.testing.assert_allclose(result.x[-1], B.P1.xf, atol=1e-6)
    clearance = (result.x[:, 0] - 2.5) ** 2 + (result.x[:, 1] - 2.5) ** 2 - 0.16
    assert clearance.min() >= -1e-6
    assert result.u[:, 0].min() >= 0.01 - 1e-6 and result.u[:, 0].max() <= 0.5 + 1e-6
    h = result.tf / 50
    x, u = result.x.T, result.u.T
    gap = x[:, 1:] - x[:, :-1] - h * B.P1.ode(x[:, :-1], u, np)
    assert np.abs(gap).max() < 1e-5


@pytest.mark.parametrize(
    "make",
    [
        pytest.param(lambda: B.OptiIpopt(B.P1, 50, expand=False), id="opti-ipopt-mx"),
        pytest.param(lambda: B.OptiIpopt(B.P1, 50, expand=True), id="opti-ipopt-expand"),
        pytest.param(lambda: B.OptiFatrop(B.P1, 50), id="opti-fatrop"),
    ],
)
def test_opti_baselines_reach_p1_optimum(make) -> None:
    baseline = make()
    first = baseline.solve()
    assert first.success
    _check_p1(first)
    again = baseline.solve()  # a re-solve starts from the same stored guess
    assert again.tf == pytest.approx(first.tf, rel=1e-9)
    assert again.iterations == first.iterations


def test_opti_to_function_matches_opti_solve() -> None:
    baseline = B.OptiIpopt(B.P1, 50, expand=True)
    reference = baseline.solve()
    baseline.make_function()
    result = baseline.solve_function()
    _check_p1(result)
    assert result.tf == pytest.approx(reference.tf, rel=1e-8)


def test_parameter_changes_the_optimum() -> None:
    baseline = B.OptiIpopt(B.P1, 50)
    baseline.set_param(10.0)
    result = baseline.solve()
    # alpha = 10: 14.4681 (right) or 14.4128 (left)
    assert min(abs(result.tf - 14.4681), abs(result.tf - 14.4128)) < 1e-3 * 14.4


def test_slsqp_reaches_p1_optimum() -> None:
    with T.blas_threads(1):  # multi-threaded OpenBLAS makes SLSQP 20-50x slower
        result = B.solve_slsqp(B.P1, 50)
    assert result.success
    _check_p1(result)
    assert result.tf >= 1.0


def test_rockit_reaches_p1_optimum() -> None:
    pytest.importorskip("rockit")
    result = B.Rockit(B.P1, 50).solve()
    assert result.success
    _check_p1(result)


@pytest.mark.parametrize(
    "value, reference, expected",
    [(2.0, 1.0, "2x"), (1.0, 4.0, "0.25x"), (5000.0, 1.0, "5000x"), (1.0, None, "—"),
     (None, 1.0, "—"), (1.0, 0.0, "—")],
)
def test_ratio(value, reference, expected) -> None:
    assert T.ratio(value, reference) == expected


@pytest.mark.parametrize(
    "seconds, expected", [(3.9e-3, "3.9 ms"), (2.5e-5, "25 µs"), (1.234, "1.23 s"), (None, "—")]
)
def test_fmt_time(seconds, expected) -> None:
    assert T.fmt_time(seconds) == expected


def test_format_table_pads_columns() -> None:
    text = T.format_table(["a", "long"], [["xyz", 1], ["w", 22]])
    assert text.splitlines() == ["a    long", "---  ----", "xyz  1", "w    22"]


def test_loglog_slope_recovers_power_law() -> None:
    ns = [100, 200, 400, 800, 1600, 3200]
    assert T.loglog_slope(ns, [3e-5 * n ** 1.5 for n in ns]) == pytest.approx(1.5, rel=1e-12)
    noisy = [2e-4 * n * f for n, f in zip(ns, [1.1, 0.9, 1.05, 0.95, 1.0, 1.02])]
    assert T.loglog_slope(ns, noisy) == pytest.approx(1.0, abs=0.05)
    with pytest.raises(ValueError, match="`xs` and `ys`"):
        T.loglog_slope([1.0], [1.0])


def test_blas_threads_pins_and_restores() -> None:
    libs = [(lib, T._first_symbol(lib, T._GET_NAMES)) for lib in T._openblas_libraries()]
    getters = [g for _, g in libs if g is not None]
    if not getters:
        pytest.skip("no OpenBLAS loaded in this process")
    before = [int(g()) for g in getters]
    with T.blas_threads(1):
        assert [int(g()) for g in getters] == [1] * len(getters)
    assert [int(g()) for g in getters] == before
