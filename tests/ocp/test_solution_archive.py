"""`Solution.load` checks an archive against its own metadata: shapes, types, names and
finiteness (a tampered or corrupt archive never loads as a good solution).
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, MultipleShooting, Solution


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]))
    o = OCP(m, 2.0)
    o.initial_state([0, 0])
    o.final_state([1, 0])
    o.minimize(running=lambda x, u: u["force"] ** 2)
    sol = o.solve(MultipleShooting(N=4))
    path = sol.save(tmp_path_factory.mktemp("arch") / "good.npz")
    with np.load(path) as data:
        arrays = {k: data[k].copy() for k in data.files}
    return sol, arrays


def _write(tmp_path, arrays, meta_change=None, **array_change):
    arrays = dict(arrays)
    meta = json.loads(str(arrays.pop("meta")))
    if meta_change:
        meta.update(meta_change)
    arrays.update(array_change)
    path = tmp_path / "tampered.npz"
    with open(path, "wb") as fh:
        np.savez(fh, meta=json.dumps(meta), **arrays)
    return path


def test_an_untouched_archive_loads_with_its_numbers(saved, tmp_path):
    sol, arrays = saved
    back = Solution.load(_write(tmp_path, arrays))
    assert back.success and back.cost == sol.cost
    np.testing.assert_array_equal(back.x, sol.x)
    assert back.state_names == ("pos", "vel")


@pytest.mark.parametrize("meta_change, arrays_change, match", [
    ({}, {"x": np.zeros((5, 3))}, r"'x' must have shape \(5, 2\).*got \(5, 3\)"),
    ({}, {"x": np.zeros(10)}, r"'x' must have shape \(5, 2\)"),
    ({}, {"u": np.zeros((4, 2))}, r"'u' must have shape \(4, 1\)"),
    ({}, {"t": np.zeros((5, 1))}, r"'t' must be a non-empty 1-D array"),
    ({}, {"t": np.array([0.0, 1.0, 0.5, 1.5, 2.0])}, r"'t' must be non-decreasing"),
    ({"success": "false"}, {}, r"'success' must be true or false, got 'false'"),
    ({"success": 1}, {}, r"'success' must be true or false"),
    ({"cost": "12"}, {}, r"'cost' must be a number"),
    ({"status": None}, {}, r"'status' must be a string"),
    ({"state_names": "pos"}, {}, r"'state_names' must be a list of identifiers"),
    ({"state_names": ["pos", "pos"]}, {}, r"'state_names' has duplicate names"),
    ({"control_names": ["not a name"]}, {}, r"'control_names' must be a list of identifiers"),
    ({"violations": [["x", "big"]]}, {}, r"'violations' entries must be \[name, amount\]"),
    ({"stats": {"iterations": 1, "bogus": 2}}, {}, r"'stats' do not fit SolveStats"),
    ({}, {"x": np.full((5, 2), np.nan)}, r"says success, but 'x' hold NaN or inf"),
    ({"cost": float("inf")}, {}, r"says success, but 'cost' hold NaN or inf"),
], ids=lambda v: str(v)[:30])
def test_a_tampered_archive_is_refused_naming_the_field(saved, tmp_path, meta_change,
                                                        arrays_change, match):
    _, arrays = saved
    with pytest.raises(ValueError, match=match):
        Solution.load(_write(tmp_path, arrays, meta_change, **arrays_change))


def test_a_failed_solution_may_hold_nan(saved, tmp_path):
    _, arrays = saved
    x = arrays["x"].copy()
    x[2, 1] = np.nan
    back = Solution.load(_write(tmp_path, arrays, {"success": False, "status": "x"}, x=x))
    assert back.success is False and np.isnan(back.x[2, 1])
