"""`BufferedCall` and `PinnedCall`: the same numbers as a plain CasADi call, fresh outputs,
clear errors.
"""

import threading

import casadi as ca
import numpy as np
import pytest

from ocpkit._casadi.fastcall import BufferedCall, PinnedCall

CALLS = pytest.mark.parametrize("Call", [BufferedCall, PinnedCall])


@pytest.fixture(scope="module")
def solver():
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    nlp = {"x": x, "p": p, "f": ca.sumsqr(x - ca.vertcat(p, 1.0)),
           "g": ca.vertcat(x[0] + x[1] + x[2], x[0] * x[1])}
    opts = {"print_time": False, "error_on_fail": False,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12}}
    return ca.nlpsol("s", "ipopt", nlp, opts)


INPUTS = dict(x0=np.array([0.3, 0.2, 0.1]), p=np.array([2.0, -1.0]), lbx=np.full(3, -5.0),
              ubx=np.full(3, 5.0), lbg=np.array([1.0, -np.inf]), ubg=np.array([1.0, 0.5]))


@CALLS
def test_matches_plain_call(solver, Call):
    out, stats = Call(solver)(INPUTS)
    ref = solver(**INPUTS)
    assert stats["success"] and stats["iter_count"] == solver.stats()["iter_count"]
    for name in solver.name_out():
        np.testing.assert_array_equal(out[name], np.asarray(ref[name]).ravel())
    # the constrained optimum: x0 + x1 + x2 = 1 pulls the unconstrained (2, -1, 1) back
    assert out["g"][0] == pytest.approx(1.0, abs=1e-9)


@CALLS
def test_outputs_are_fresh_and_inputs_untouched(solver, Call):
    call = Call(solver)
    before = {k: v.copy() for k, v in INPUTS.items()}
    first, _ = call(INPUTS)
    second, _ = call({**INPUTS, "p": np.array([0.0, 0.0])})
    assert not np.shares_memory(first["x"], second["x"])
    assert not np.allclose(first["x"], second["x"])
    for k, v in before.items():
        np.testing.assert_array_equal(INPUTS[k], v)


@CALLS
def test_threads_are_serialized(solver, Call):
    # plain concurrent calls of one IPOPT instance crash; through the buffer they queue
    call = Call(solver)
    expected, _ = call(INPUTS)
    results = []

    def work():
        for _ in range(5):
            results.append(call(INPUTS)[0]["x"])

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 15
    for x in results:
        np.testing.assert_allclose(x, expected["x"], rtol=0, atol=1e-12)


@CALLS
def test_bad_inputs_are_named(solver, Call):
    call = Call(solver)
    with pytest.raises(ValueError, match="'lbx'.*2 values, expected 3"):
        call({**INPUTS, "lbx": np.zeros(2)})
    with pytest.raises(ValueError, match="unknown inputs.*'x_0'"):
        call({**INPUTS, "x_0": np.zeros(3)})


def test_a_missing_input_is_zero_again_after_a_given_one(solver):
    """PinnedCall keeps its arrays between calls: an input left out must not keep the last
    call's value.
    """
    call = PinnedCall(solver)
    with_p, _ = call(INPUTS)
    without = {k: v for k, v in INPUTS.items() if k != "p"}
    got, _ = call(without)
    ref, _ = BufferedCall(solver)(without)
    np.testing.assert_array_equal(got["x"], ref["x"])
    assert not np.allclose(got["x"], with_p["x"])
