"""The JSON-lines result file: append, reload, cut lines, last record wins."""

import json
import math

import numpy as np
import pytest

from ocpkit.bench import ResultStore
from ocpkit.bench.store import StoreWarning, to_jsonable


def test_append_and_load_round_trip(tmp_path):
    store = ResultStore(tmp_path / "study")
    assert store.path == tmp_path / "study" / "results.jsonl"
    assert store.load() == {}
    store.append({"key": "a", "objective": np.float64(1.5), "sizes": np.array([1, 2])})
    store.append({"key": "b", "objective": float("nan")})
    assert store.load() == {"a": {"key": "a", "objective": 1.5, "sizes": [1, 2]},
                            "b": {"key": "b", "objective": None}}
    assert len(store.path.read_text().splitlines()) == 2


def test_a_line_cut_by_a_kill_is_skipped_and_the_next_record_starts_a_new_line(tmp_path):
    store = ResultStore(tmp_path / "r.jsonl")
    store.append({"key": "a", "v": 1})
    with open(store.path, "a") as fh:
        fh.write('{"key": "b", "v"')  # killed mid-write
    with pytest.warns(StoreWarning, match="line 2: skipped"):
        assert list(store.load()) == ["a"]
    store.append({"key": "c", "v": 3})
    lines = store.path.read_text().splitlines()
    assert lines[-1] == '{"key": "c", "v": 3}'
    with pytest.warns(StoreWarning, match="line 2: skipped"):
        assert list(store.load()) == ["a", "c"]


def test_last_record_of_a_key_wins(tmp_path):
    store = ResultStore(tmp_path / "r.jsonl")
    store.extend([{"key": "a", "v": 1}, {"key": "b", "v": 2}, {"key": "a", "v": 3}])
    assert store.load() == {"b": {"key": "b", "v": 2}, "a": {"key": "a", "v": 3}}
    assert [r["v"] for r in store.records()] == [2, 3]


def test_record_needs_a_key(tmp_path):
    with pytest.raises(ValueError, match="'key'"):
        ResultStore(tmp_path).append({"v": 1})


def test_to_jsonable():
    out = to_jsonable({"a": (np.int64(3), np.inf), 2: {"b": np.arange(2.0)}, "c": object})
    assert out["a"] == [3, None] and out["2"] == {"b": [0.0, 1.0]} and out["c"].startswith("<class")
    assert json.loads(json.dumps(out)) == out
    assert not any(isinstance(v, float) and not math.isfinite(v) for v in out["a"])
