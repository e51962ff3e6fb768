"""The result file under stress: two studies at once, torn and malformed lines, and a
timed-out case that started a process of its own.
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from _bench_helpers import spawn_and_hang

from ocpkit.bench import ResultStore
from ocpkit.bench.executors import CaseTimeout, run_isolated
from ocpkit.bench.store import StoreWarning

HELPERS = str(Path(__file__).parent)

STUDY = textwrap.dedent("""
    import sys
    sys.path.insert(0, {helpers!r})
    from _bench_helpers import quick_runner
    from ocpkit.bench import grid_study
    study = grid_study(["block-move", "di-min-time"], ["ms-euler", "ms-rk4"], [10, 20, 30],
                       repeats=1, timeout=60)
    study.run({out!r}, jobs=1, progress=sys.stdout, runner=quick_runner)
    print("cases", len(study.cases()))
""")


def test_two_studies_on_one_file_run_each_case_once(tmp_path):
    out = tmp_path / "results.jsonl"
    code = STUDY.format(helpers=HELPERS, out=str(out))
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-1500:] for o in outs]
    keys = [json.loads(line)["key"] for line in out.read_text().splitlines()]
    counts = collections.Counter(keys)
    assert len(counts) == 12  # 2 problems x 2 methods x 3 meshes x 1 solver
    assert set(counts.values()) == {1}
    # the study that waited said so
    assert any("in use by another study" in o[0] for o in outs)


def test_a_torn_last_line_and_a_malformed_record_are_skipped_reported_and_moved(tmp_path):
    store = ResultStore(tmp_path / "r.jsonl")
    store.append({"key": "a", "v": 1})
    with open(store.path, "a") as fh:
        fh.write('{"key": ["x"]}\n')  # malformed: the key is not a string
        fh.write('[1, 2]\n')  # not an object
        fh.write('{"key": "b", "v"')  # torn: killed mid-write
    with pytest.warns(StoreWarning) as caught:
        assert list(store.load()) == ["a"]
    text = " ".join(str(w.message) for w in caught)
    assert "line 2" in text and "line 3" in text and "line 4" in text
    assert "cut short" in text and "not a record" in text
    with pytest.warns(StoreWarning, match="3 line"):
        assert store.repair() == 3
    assert store.path.read_text() == '{"key": "a", "v": 1}\n'
    rejected = [json.loads(x) for x in
                store.path.with_name("r.jsonl.rejected").read_text().splitlines()]
    assert [r["line"] for r in rejected] == [2, 3, 4]
    assert rejected[2]["text"] == '{"key": "b", "v"'
    store.append({"key": "c", "v": 3})
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", StoreWarning)  # clean now
        assert list(store.load()) == ["a", "c"]


def test_repair_of_a_clean_file_changes_nothing(tmp_path):
    store = ResultStore(tmp_path / "r.jsonl")
    store.extend([{"key": "a"}, {"key": "b"}])
    before = store.path.stat().st_mtime_ns
    assert store.repair() == 0
    assert store.path.stat().st_mtime_ns == before


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as fh:
            state = next(line for line in fh if line.startswith("State:"))
    except (FileNotFoundError, ProcessLookupError):
        return False
    return "Z" not in state.split()[1]  # a zombie waits only to be reaped: it is dead


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
def test_a_timed_out_case_leaves_no_orphaned_grandchild(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    with pytest.raises(CaseTimeout):
        run_isolated(spawn_and_hang, (str(pid_file),), timeout=3.0)
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 5
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pid)


def test_the_lock_is_released_after_a_study(tmp_path):
    import fcntl

    store = ResultStore(tmp_path / "r.jsonl")
    with store.locked():
        lock = store.path.with_name("r.jsonl.lock")
        assert lock.read_text().strip() == f"pid {os.getpid()}"
    with open(lock) as fh:  # free again
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)


def test_atomic_write_leaves_the_old_file_on_error(tmp_path):
    from ocpkit.bench.store import atomic_write

    path = tmp_path / "results.md"
    path.write_text("old\n")
    with pytest.raises(RuntimeError):
        with atomic_write(path) as fh:
            fh.write("half of the new")
            raise RuntimeError("killed")
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["results.md"]
    with atomic_write(path) as fh:
        fh.write("new\n")
    assert path.read_text() == "new\n"
