"""`OCP.statement`: the read-only view of the statement that the layers above the OCP read."""

import numpy as np
import pytest

from ocpkit.dynamics import Unicycle
from ocpkit.ocp import OCP, FreeTime, MultipleShooting
from ocpkit.ocp.export import to_function
from ocpkit.ocp.statement import StatementOwner, StatementView


def _ocp():
    ocp = OCP(Unicycle(), horizon=FreeTime(guess=8.0, lower=1.0, upper=30.0))
    ocp.initial_state([0.0, 0.0, 0.0])
    ocp.final_state(x=2.0, y=1.0)
    ocp.bound_state("y", -1.0, 3.0)
    ocp.parameter("w", [2.0, 3.0])
    ocp.variable("c", guess=0.5, lower=0.0, upper=1.0)
    ocp.minimize(running=lambda x, u: 1 + u["v"] ** 2 + u["om"] ** 2)
    return ocp


def test_the_view_reads_the_numbers_and_follows_the_ocp():
    ocp = _ocp()
    st = ocp.statement
    assert isinstance(st, StatementView) and isinstance(ocp, StatementOwner)
    assert dict(st.initial) == {0: 0.0, 1: 0.0, 2: 0.0} and dict(st.final) == {0: 2.0, 1: 1.0}
    lo, hi = st.state_bounds
    np.testing.assert_array_equal(lo, [-np.inf, -1.0, -np.inf])
    np.testing.assert_array_equal(hi, [np.inf, 3.0, np.inf])
    assert st.bounded_states == (1,)
    np.testing.assert_array_equal(st.parameter_values, [2.0, 3.0])
    assert list(st.parameter_symbols) == ["w"] and st.parameter_symbols["w"].numel() == 2
    np.testing.assert_array_equal(st.variable_guess, [0.5])
    assert [b.tolist() for b in st.variable_bounds] == [[0.0], [1.0]]
    np.testing.assert_array_equal(st.variable_values({"c": 0.25}), [0.25])
    ocp.bound_state("x", 0.0, 4.0)
    ocp.set_parameter("w", [5.0, 6.0])
    assert st.bounded_states == (0, 1) and st.state_bounds[1][0] == 4.0
    np.testing.assert_array_equal(st.parameter_values, [5.0, 6.0])


def test_the_view_cannot_change_the_statement():
    st = _ocp().statement
    lo, _ = st.state_bounds
    with pytest.raises(ValueError, match="read-only"):
        lo[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        st.control_bounds[1][0] = 9.0
    with pytest.raises(TypeError):
        st.final[2] = 1.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        st.extra = 1  # type: ignore[attr-defined]
    st.parameters["w"][0] = 99.0  # a copy
    assert st.parameter_values[0] == 2.0


def test_the_views_start_and_bounds_are_the_solves():
    ocp = _ocp()
    nlp = ocp.build(MultipleShooting(N=10))
    w0, duals = ocp.statement.start(nlp, None)
    assert duals == {}
    sol = ocp.solve(MultipleShooting(N=10), solver_options={"max_iter": 0})
    # A zero-iteration solve returns its start point: the view's start, exactly.
    np.testing.assert_array_equal(sol._w, w0)
    lbx, ubx, _, _ = ocp.statement.bounds(nlp)
    np.testing.assert_array_equal(lbx[nlp.maps.x_idx[:, 1]], np.full(11, -1.0))
    np.testing.assert_array_equal(ubx[nlp.maps.x_idx[:, 1]], np.full(11, 3.0))


def test_export_checks_its_argument_by_isinstance():
    with pytest.raises(TypeError, match="`ocp` must be an ocpkit OCP, got StatementView"):
        to_function(_ocp().statement, MultipleShooting(N=5))
