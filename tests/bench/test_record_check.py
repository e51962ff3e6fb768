"""A results line that parses, with the right key but garbage fields, is rejected like a
torn line: it does not count as a finished case, and the report never sees it.
"""

from __future__ import annotations

import json
import re

import pytest

from ocpkit.bench.record_check import record_problem
from ocpkit.bench.store import ResultStore, StoreWarning

GOOD = {"key": "p1|ms|20|ipopt", "problem": "p1", "method": "ms", "N": 20, "solver": "ipopt",
        "success": True, "status": "ok", "objective": 1.5, "iterations": 12,
        "solve_times": [0.1, 0.2], "reason": None}


@pytest.mark.parametrize("field, value, match", [
    ("success", "yes", r"'success' must be true or false"),
    ("success", 1, r"'success' must be true or false"),
    ("objective", [1, 2], r"'objective' must be a number or null"),
    ("objective", "1.5", r"'objective' must be a number"),
    ("N", -3, r"'N' must be an integer >= 0"),
    ("iterations", 2.5, r"'iterations' must be an integer"),
    ("status", 7, r"'status' must be a string"),
    ("solve_times", [0.1, "x"], r"'solve_times' must be a list of numbers"),
    ("reason", {"a": 1}, r"'reason' must be a string or null"),
])
def test_a_bad_field_is_named(field, value, match):
    assert record_problem(GOOD) is None
    why = record_problem({**GOOD, field: value})
    assert why is not None and re.search(match, why), why


def test_the_store_skips_and_repairs_a_garbage_record_like_a_torn_line(tmp_path):
    store = ResultStore(tmp_path)
    other = {**GOOD, "key": "p1|ms|50|ipopt"}
    lines = [json.dumps(GOOD), json.dumps({**other, "success": "false"}), '{"key": "torn']
    store.path.parent.mkdir(parents=True, exist_ok=True)
    store.path.write_text("\n".join(lines) + "\n")
    with pytest.warns(StoreWarning) as caught:
        records = store.load()
    assert list(records) == [GOOD["key"]]  # the garbage record is not a finished case
    messages = [str(w.message) for w in caught]
    assert any("line 2: skipped, not a usable record: field 'success'" in m for m in messages)
    assert any("line 3: skipped, not a whole JSON line" in m for m in messages)
    with pytest.warns(StoreWarning, match="2 line\\(s\\) that were not records moved"):
        assert store.repair() == 2
    assert [json.loads(x)["key"] for x in store.path.read_text().splitlines()] == [GOOD["key"]]
