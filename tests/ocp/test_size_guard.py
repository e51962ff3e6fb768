"""The memory and time estimate of an NLP build (and of rollout arrays), against the NLP's
real expression graph, and the errors that give the estimate and the limit.
"""

from __future__ import annotations

import time

import casadi as ca
import pytest

from ocpkit._resources import TIME_LIMIT, available_memory, check_budget, format_bytes
from ocpkit.dynamics import Unicycle
from ocpkit.dynamics.rollout import check_rollout_memory
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, SingleShooting
from ocpkit.ocp.session.size_guard import (
    BYTES_PER_NODE,
    SECONDS_PER_NODE,
    check_nlp_size,
    check_phases_size,
    nlp_estimate,
)


def test_the_estimate_counts_model_evaluations():
    m = Unicycle()
    n_f = m.f.n_instructions()
    nodes, nw, what = nlp_estimate(MultipleShooting(N=50, integrator="rk4", substeps=3), m)
    assert nodes == 50 * 3 * 4 * (n_f + 2 * 3)
    assert nw == 51 * 3 + 50 * 2
    assert what == "`N` = 50, `substeps` = 3; nx = 3, nu = 2"
    nodes, nw, what = nlp_estimate(DirectCollocation(N=20, degree=4), m)
    assert nodes == 20 * 4 * (n_f + 2 * 3 + 5 * 3)
    assert nw == 21 * 3 + 20 * 2 + 20 * 4 * 3
    assert what.startswith("`N` = 20, `degree` = 4")
    nodes_euler, _, _ = nlp_estimate(MultipleShooting(N=50, integrator="euler"), m)
    assert nodes_euler == 50 * (n_f + 6)


@pytest.mark.parametrize("transcription", [
    MultipleShooting(N=40, integrator="rk4"), MultipleShooting(N=40, integrator="euler"),
    DirectCollocation(N=20), SingleShooting(N=20)])
def test_the_estimate_is_within_a_factor_of_the_built_graph(transcription):
    o = OCP(Unicycle(), 5.0)
    o.initial_state([0, 0, 0])
    o.final_state([1, 1, 0])
    o.minimize(running=lambda x, u: u["v"] ** 2 + u["om"] ** 2)
    nlp = o.build(transcription)
    real = ca.Function("a", [nlp.w, nlp.p], [nlp.f, nlp.g]).n_instructions()
    nodes, nw, _ = nlp_estimate(transcription, o.model)
    assert 0.3 < real / nodes < 3.0, (real, nodes)
    if not isinstance(transcription, SingleShooting):
        assert 0.5 < nlp.maps.nw / nw < 2.0, (nlp.maps.nw, nw)


def test_a_build_past_the_memory_is_refused_before_any_work():
    m = Unicycle()
    tr = MultipleShooting(N=10 ** 6, substeps=10)
    nodes, _, _ = nlp_estimate(tr, m)
    with pytest.raises(ValueError) as caught:
        check_nlp_size(tr, m, memory=2 ** 30)
    msg = str(caught.value)
    assert msg.startswith("MultipleShooting(`N` = 1,000,000, `substeps` = 10; nx = 3, nu = 2) "
                          "is too large: it needs about ")
    assert format_bytes(nodes * BYTES_PER_NODE) in msg and "than the 1 GiB available" in msg
    assert "a smaller `N`, fewer `substeps` or a lower `degree`" in msg
    o = OCP(m, 1.0)
    o.minimize(running=lambda x, u: u["v"] ** 2)
    t0 = time.perf_counter()
    if available_memory() is not None and available_memory() < nodes * BYTES_PER_NODE:
        with pytest.raises(ValueError, match="is too large"):
            o.build(tr)
        assert time.perf_counter() - t0 < 5.0 and o.n_builds == 0


def test_a_build_past_the_time_limit_is_refused():
    m = Unicycle()
    tr = MultipleShooting(N=10 ** 6, substeps=10)
    nodes, _, _ = nlp_estimate(tr, m)
    assert nodes * SECONDS_PER_NODE > TIME_LIMIT
    with pytest.raises(ValueError, match=r"would take about 3\.56 h .* limit of 1 h"):
        check_nlp_size(tr, m, memory=2 ** 60)
    check_nlp_size(MultipleShooting(N=1000), m)  # a usual size passes


def test_check_budget_and_format_bytes():
    assert format_bytes(1536) == "1.5 KiB" and format_bytes(3 * 2 ** 30) == "3 GiB"
    assert format_bytes(100) == "100 B"
    check_budget("`x` = 1", 10.0, 1.0, memory=100)
    with pytest.raises(ValueError, match=r"^`x` = 1 is too large: it needs about 200 B of "
                                         r"memory \(d\), more than the 100 B available"):
        check_budget("`x` = 1", 200.0, detail="d", memory=100)
    assert available_memory() is None or available_memory() > 2 ** 20


def test_rollout_arrays_past_the_memory_are_refused():
    check_rollout_memory(100, 1000, 3, 2, memory=2 ** 30)
    with pytest.raises(ValueError, match=r"^`n_rollouts` = 1,000 x `steps` = 1,000 "
                                         r"\(nx = 3, nu = 2\) is too large: it needs about "
                                         r"84 MiB .* than the 1 MiB available; use fewer"):
        check_rollout_memory(1000, 1000, 3, 2, memory=2 ** 20)


def test_phases_are_refused_on_their_summed_estimate_naming_each_phase():
    m = Unicycle()
    tr = MultipleShooting(N=10 ** 5)
    nodes, _, _ = nlp_estimate(tr, m)
    limit = int(1.5 * nodes * BYTES_PER_NODE)  # one phase fits, two do not
    check_nlp_size(tr, m, memory=limit)
    with pytest.raises(ValueError) as caught:
        check_phases_size([tr, tr], [m, m], memory=limit)
    msg = str(caught.value)
    assert msg.startswith("phase 0: MultipleShooting(`N` = 100,000, `substeps` = 1; nx = 3, "
                          "nu = 2); phase 1: MultipleShooting(`N` = 100,000, ")
    assert f"is too large: it needs about {format_bytes(2 * nodes * BYTES_PER_NODE)}" in msg
    check_phases_size([tr, tr], [m, m], memory=4 * limit)


def test_a_trajectory_past_the_time_limit_is_refused_before_any_work():
    from ocpkit.ocp import Trajectory

    phases = []
    for _ in range(2):
        o = OCP(Unicycle(), 1.0)
        o.minimize(running=lambda x, u: u["v"] ** 2)
        phases.append(o)
    traj = Trajectory(phases)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"phase 1: MultipleShooting\(`N` = 1,000,000.*"
                                         r"(is too large|would take about)"):
        traj.solve([MultipleShooting(N=10), MultipleShooting(N=10 ** 6, substeps=10)],
                   solver="ipopt")
    assert time.perf_counter() - t0 < 5.0
