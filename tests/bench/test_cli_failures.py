"""`ocpkit bench` ends in one clear line and an exit code, never a traceback: bad
``--scheduler``, ``--out`` naming a file, a ``--problem`` that is no problem, an unreachable
scheduler, and a study stopped by a read-only folder, a full disk or Ctrl-C.
"""

from __future__ import annotations

import errno
import re
import socket

import pytest

from ocpkit.bench import cli as bench_cli
from ocpkit.cli import main
from ocpkit.errors import StoreError

BASE = ["bench", "--problem", "p1-alpha1", "--method", "ms-euler", "--N", "5", "--repeats", "1",
        "--no-figures", "--quiet"]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed again: nothing listens there


@pytest.mark.parametrize("extra, match", [
    (["--scheduler", "not-an-address"], r"`--scheduler` must be a Dask scheduler address"),
    (["--scheduler", "tcp://host:99999"], r"`--scheduler` must be a Dask scheduler address"),
    (["--problem", "os:path"], r"`--problem os:path` must name a Problem .* got a module"),
    (["--problem", "json:dumps"], r"`--problem json:dumps` must name a Problem .* function"),
    (["--problem", "no_such_module_x:p"], r"`--problem no_such_module_x:p`: cannot import"),
    (["--problem", "os:no_such_attr"], r"`--problem os:no_such_attr`: module 'os' has no"),
])
def test_bad_bench_arguments_exit_2_in_one_line(extra, match, capsys, tmp_path):
    assert main([*BASE, "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re.search(match, err), err


def test_out_naming_a_file_is_refused(capsys, tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main([*BASE, "--out", str(f)]) == 2
    assert "`--out` must be a folder, got the file" in capsys.readouterr().err
    assert f.read_text() == "x"


def test_an_unreachable_scheduler_is_refused_at_once(capsys, tmp_path):
    import time
    t0 = time.monotonic()
    code = main([*BASE, "--out", str(tmp_path / "o"), "--scheduler",
                 f"tcp://127.0.0.1:{_free_port()}"])
    assert code == 2 and time.monotonic() - t0 < 10  # not Dask's 30 s
    assert "cannot be reached" in capsys.readouterr().err


@pytest.mark.parametrize("raised, code, match", [
    (OSError(errno.EROFS, "Read-only file system"), 1, r"cannot write the results in .*"
     r"Read-only file system"),
    (OSError(errno.ENOSPC, "No space left on device"), 1, r"No space left on device"),
    (KeyboardInterrupt(), 130, r"interrupted; the finished cases are kept"),
    (StoreError("cannot write the results in /x/o: No space left on device (the finished "
                "cases are kept in /x/o/results.jsonl; ...)", errno.ENOSPC, "/x/o"), 1,
     r"^ocpkit bench: error: cannot write the results in /x/o: No space left on device"),
])
def test_a_study_stopped_by_the_system_ends_in_one_line(raised, code, match, capsys,
                                                        tmp_path, monkeypatch):
    def stop(self, *a, **k):
        raise raised
    monkeypatch.setattr(bench_cli.Study, "run", stop)
    assert main([*BASE, "--out", str(tmp_path / "o")]) == code
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re.search(match, err), err
