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
