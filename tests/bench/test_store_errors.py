"""`Study.run` from Python on a results folder that cannot be written (read-only, a full
disk): one `StoreError` line naming the folder, and the cases finished before are kept.
"""

from __future__ import annotations

import errno
import json
import os

import pytest
from _bench_helpers import quick_runner

from ocpkit.bench import ResultStore, grid_study
from ocpkit.bench.store import ResultStore as StoreClass
from ocpkit.errors import StoreError


def _study():
    return grid_study(["block-move"], ["ms-euler"], [10, 20], repeats=1, timeout=60)


def test_a_full_disk_mid_study_is_one_line_naming_the_folder_and_keeps_the_finished(
        tmp_path, monkeypatch):
    out = tmp_path / "results"
    real = StoreClass._append_line
    written = []

    def fill_up(self, line):
        if len(written) == 1:  # the disk is full from the second record on
            raise OSError(errno.ENOSPC, "No space left on device")
        real(self, line)
        written.append(json.loads(line)["key"])

    monkeypatch.setattr(StoreClass, "_append_line", fill_up)
    study = _study()
    with pytest.raises(StoreError) as caught:
        study.run(out, progress=None, runner=quick_runner)
    exc = caught.value
    message = str(exc)
    assert len(message.splitlines()) == 1
    assert f"cannot write the results in {out}: No space left on device" in message
    assert exc.errno == errno.ENOSPC and exc.folder == str(out)
    assert isinstance(exc, OSError) and exc.__cause__ is None  # no chained system text
    assert len(exc.unsaved) == 1 and exc.unsaved[0]["key"] not in written
    kept = ResultStore(out).load()
    assert list(kept) == written and len(kept) == 1  # nothing written before is lost
    # the space is back: the same study resumes and runs only the missing case
    monkeypatch.setattr(StoreClass, "_append_line", real)
    records = study.run(out, progress=None, runner=quick_runner)
    assert len(records) == 2
    assert {r["key"] for r in records} == set(written) | {exc.unsaved[0]["key"]}


def test_a_read_only_folder_is_one_line_naming_the_folder(tmp_path, monkeypatch):
    out = tmp_path / "ro"
    out.mkdir()
    if os.geteuid() != 0:  # a real read-only folder (root writes anywhere)
        out.chmod(0o555)
    else:
        import ocpkit.bench.store as store_module

        def read_only(path, *args, **kwargs):
            raise OSError(errno.EROFS, "Read-only file system", str(path))

        monkeypatch.setattr(store_module, "open", read_only, raising=False)
    try:
        with pytest.raises(StoreError) as caught:
            _study().run(out, progress=None, runner=quick_runner)
    finally:
        out.chmod(0o755)
    message = str(caught.value)
    assert len(message.splitlines()) == 1 and message.startswith(
        f"cannot write the results in {out}: ")
    assert caught.value.errno in (errno.EACCES, errno.EROFS)
    assert list(out.iterdir()) == []  # nothing half-written


def test_an_unreadable_results_file_is_a_store_error(tmp_path, monkeypatch):
    store = ResultStore(tmp_path / "r.jsonl")
    store.append({"key": "a", "v": 1})
    import ocpkit.bench.store as store_module

    def broken(path, *args, **kwargs):
        raise OSError(errno.EIO, "Input/output error", str(path))

    monkeypatch.setattr(store_module, "open", broken, raising=False)
    with pytest.raises(StoreError, match=rf"cannot read the results in {tmp_path}: "
                                         r"Input/output error"):
        store.load()
