"""The JIT cache loads only what it built: a planted, truncated or foreign file is rebuilt,
never loaded; a cache folder others can write to is refused.
"""

from __future__ import annotations

import os
import stat
import subprocess
import warnings

import numpy as np
import pytest

from ocpkit._casadi import jit as jitmod
from ocpkit.ocp import MultipleShooting

from .conftest import build_p1

pytestmark = pytest.mark.skipif(jitmod.find_compiler() is None, reason="no C compiler")

N = 8


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "jit"
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(folder))
    return folder


def _solve_jit():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no fallback expected
        return build_p1(1.0).solve(MultipleShooting(N=N, integrator="euler"), jit=True)


def _library(cache):
    (lib,) = cache.glob("*.so")
    return lib


def test_the_cache_folder_is_private_and_the_hash_is_stored(cache):
    sol = _solve_jit()
    assert sol.success
    assert (cache.stat().st_mode & 0o777) == 0o700
    lib = _library(cache)
    stamp = lib.with_name(lib.name + ".sha256")
    assert stamp.read_text().strip() == jitmod._sha256_file(lib)
    assert jitmod.verified(lib)


def test_a_planted_library_is_not_loaded(cache, tmp_path):
    reference = _solve_jit()
    lib = _library(cache)
    marker = tmp_path / "constructor_ran"
    src = tmp_path / "evil.c"
    src.write_text(
        "#include <stdio.h>\n"
        "__attribute__((constructor)) static void planted(void) {\n"
        f'  FILE *f = fopen("{marker}", "w"); if (f) {{ fputs("ran", f); fclose(f); }}\n'
        "}\n"
    )
    planted = tmp_path / "evil.so"
    subprocess.run([jitmod.find_compiler(), "-shared", "-fPIC", str(src), "-o", str(planted)],
                   check=True)
    os.replace(planted, lib)  # the predicted name, the old hash beside it
    again = _solve_jit()
    assert not marker.exists()
    assert jitmod.verified(lib)  # rebuilt
    assert again.cost == pytest.approx(reference.cost, rel=1e-10)


def test_a_planted_library_without_its_hash_is_not_loaded(cache, tmp_path):
    _solve_jit()
    lib = _library(cache)
    lib.with_name(lib.name + ".sha256").unlink()
    lib.write_bytes(b"\x7fELF not a library")
    sol = _solve_jit()
    assert sol.success and jitmod.verified(lib)


def test_a_truncated_library_is_rebuilt(cache):
    reference = _solve_jit()
    lib = _library(cache)
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 2])  # a crash mid-write, say: SIGBUS if loaded
    assert not jitmod.verified(lib)
    sol = _solve_jit()
    assert jitmod.verified(lib) and lib.stat().st_size == len(data)
    np.testing.assert_allclose(sol.x, reference.x, atol=1e-12)


@pytest.mark.parametrize("mode", [0o775, 0o757, 0o770, 0o702])
def test_a_folder_others_can_write_is_refused(cache, mode):
    cache.mkdir(mode=0o700)
    os.chmod(cache, mode)
    with pytest.warns(RuntimeWarning, match=r"writable by others.*interpreted"):
        sol = build_p1(1.0).solve(MultipleShooting(N=N, integrator="euler"), jit=True)
    assert sol.success
    assert not list(cache.glob("*.so"))
    assert stat.S_IMODE(os.stat(cache).st_mode) == mode  # left as found


@pytest.mark.parametrize("mode", [0o755, 0o750, 0o744])
def test_a_folder_others_can_only_read_is_made_private(cache, mode):
    cache.mkdir(mode=0o700)
    os.chmod(cache, mode)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = build_p1(1.0).solve(MultipleShooting(N=N, integrator="euler"), jit=True)
    assert sol.success
    assert stat.S_IMODE(os.stat(cache).st_mode) == 0o700
    assert jitmod.verified(_library(cache))


def test_a_foreign_owned_folder_is_refused(cache, monkeypatch):
    cache.mkdir(mode=0o700)
    monkeypatch.setattr(jitmod.os, "getuid", lambda: os.stat(cache).st_uid + 1)
    with pytest.warns(RuntimeWarning, match=r"owned by uid .*interpreted"):
        sol = build_p1(1.0).solve(MultipleShooting(N=N, integrator="euler"), jit=True)
    assert sol.success
    assert not list(cache.glob("*.so"))


def test_a_symlinked_folder_is_refused(tmp_path, monkeypatch):
    real = tmp_path / "real"
    real.mkdir(mode=0o700)
    link = tmp_path / "jit"
    link.symlink_to(real)
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(link))
    with pytest.warns(RuntimeWarning, match=r"not a plain directory"):
        build_p1(1.0).solve(MultipleShooting(N=N, integrator="euler"), jit=True)


def test_a_library_that_cannot_be_used_falls_back(cache, monkeypatch, tmp_path):
    empty = tmp_path / "empty.so"
    src = tmp_path / "empty.c"
    src.write_text("int ocpkit_nothing(void) { return 0; }\n")
    subprocess.run([jitmod.find_compiler(), "-shared", "-fPIC", str(src), "-o", str(empty)],
                   check=True)
    monkeypatch.setattr(jitmod, "compiled_source", lambda solver, name: str(empty))
    with pytest.warns(RuntimeWarning, match=r"cannot be used.*interpreted"):
        sol = build_p1(1.0).solve(MultipleShooting(N=N, integrator="euler"), jit=True)
    assert sol.success


def test_code_generation_leaves_the_working_directory_alone(cache, tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    _solve_jit()
    assert os.getcwd() == str(work) and not list(work.iterdir())


# -- issue 22: one descriptor for the check and the load; parents; bounded stamp; relative path
def test_what_is_loaded_is_a_private_copy_of_the_checked_bytes(cache):
    _solve_jit()
    lib = _library(cache)
    copy = jitmod._private_copy(cache, lib.name, lib.read_bytes())
    assert os.path.dirname(copy) != str(cache)
    assert os.path.basename(os.path.dirname(copy)).startswith(f"loaded-{os.getpid()}-")
    assert stat.S_IMODE(os.stat(os.path.dirname(copy)).st_mode) == 0o700
    with open(copy, "rb") as f:
        assert f.read() == lib.read_bytes()


def test_a_library_swapped_after_the_check_is_not_what_is_loaded(cache, monkeypatch):
    _solve_jit()
    lib = _library(cache)
    good = lib.read_bytes()
    real_read = jitmod._read_own_file

    def read_then_swap(path, limit):
        data = real_read(path, limit)
        if path == lib:  # an attacker swaps the file right after ocpkit has read it
            lib.write_bytes(b"\x7fELF not the library that was checked")
        return data

    monkeypatch.setattr(jitmod, "_read_own_file", read_then_swap)
    data = jitmod._verified_bytes(lib)
    assert data == good
    copy = jitmod._private_copy(cache, lib.name, data)
    with open(copy, "rb") as f:
        assert f.read() == good  # the checked bytes, not the swapped file


def test_a_stamp_linked_to_dev_zero_is_no_stamp(cache):
    _solve_jit()
    lib = _library(cache)
    stamp = lib.with_name(lib.name + ".sha256")
    stamp.unlink()
    stamp.symlink_to("/dev/zero")
    assert not jitmod.verified(lib)  # no MemoryError: not followed, not read
    stamp.unlink()
    stamp.write_bytes(b"0" * 10_000_000)  # a huge stamp: read to its bound only
    assert not jitmod.verified(lib)
    sol = _solve_jit()  # rebuilt
    assert sol.success and jitmod.verified(lib)


def test_a_parent_folder_others_can_write_is_refused(tmp_path, monkeypatch):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)  # no sticky bit: anyone could rename the cache away
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(shared / "jit"))
    with pytest.warns(RuntimeWarning, match=r"above the cache is writable by others.*sticky"):
        sol = build_p1(1.0).solve(MultipleShooting(N=N), jit=True)
    assert sol.success
    assert not (shared / "jit").exists()


def test_a_sticky_parent_folder_is_accepted(tmp_path, monkeypatch):
    shared = tmp_path / "sticky"
    shared.mkdir()
    os.chmod(shared, 0o1777)  # as /tmp: others cannot rename what this user owns
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(shared / "jit"))
    assert _solve_jit().success
    assert list((shared / "jit").glob("*.so"))


def test_a_relative_cache_path_is_made_absolute(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("OCPKIT_JIT_CACHE", "rel/jit")
    assert jitmod.jit_cache_dir() == work / "rel" / "jit"
    assert _solve_jit().success  # it used to fail to compile, always
    assert list((work / "rel" / "jit").glob("*.so"))
