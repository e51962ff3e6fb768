"""Optional code generation: compile an NLP's functions with the system C compiler, cached on disk.

`compiled_source` generates C code for every function a built solver needs (in memory,
with ``casadi.CodeGenerator``), compiles it into a shared library named by the hash
of that code, and returns the library's path, which ``casadi.nlpsol`` takes in place of
the symbolic problem. The same problem, built again in another process, finds the library
in the cache and compiles nothing. Without a compiler it warns and returns None, and the
caller keeps the interpreted functions.

The cache is private (a 0700 folder of this user; any other is refused with a warning),
and a library is loaded only if its SHA-256 matches the one stored when it was built.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import shutil
import stat
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["compiled_source", "compiled_functions", "jit_cache_dir", "private_cache_dir",
           "verified", "find_compiler", "JIT_FLAGS"]

JIT_FLAGS = ("-O1", "-fPIC", "-shared")  # -O2 compiles 2-3x longer for ~no gain here


def jit_cache_dir() -> Path:
    """The folder of compiled NLPs: ``$OCPKIT_JIT_CACHE`` or ``~/.cache/ocpkit/jit``."""
    base = os.environ.get("OCPKIT_JIT_CACHE")
    return Path(base) if base else Path.home() / ".cache" / "ocpkit" / "jit"


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def private_cache_dir() -> Path | None:
    """`jit_cache_dir`, created 0700 if missing (an existing one only readable by others is
    made 0700); None (with a warning) unless it is a real directory owned by this user
    that nobody else can write to.

    A library in the cache is loaded into the process, so a directory that someone else
    could write to (group- or world-writable, another owner, a symlink) is a way to run
    their code: it is refused, and the interpreted functions are used.
    """
    cache = jit_cache_dir()
    try:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.mkdir(mode=0o700, exist_ok=True)
        st = os.lstat(cache)
    except OSError as exc:
        _fallback(f"the cache folder {cache} cannot be created ({exc})")
        return None
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        _fallback(f"the cache folder {cache} is not a plain directory")
        return None
    if st.st_uid != os.getuid():
        _fallback(f"the cache folder {cache} is owned by uid {st.st_uid}, not by this user "
                  f"(uid {os.getuid()})")
        return None
    if st.st_mode & 0o022:
        _fallback(f"the cache folder {cache} is writable by others (mode "
                  f"{stat.S_IMODE(st.st_mode):04o}); `chmod 700` it or set $OCPKIT_JIT_CACHE")
        return None
    if st.st_mode & 0o077:
        # Readable by others but writable by this user only (0755: what earlier versions
        # created): nobody else could have planted a file; make it private.
        try:
            os.chmod(cache, 0o700)
        except OSError as exc:
            _fallback(f"the cache folder {cache} is readable by others (mode "
                      f"{stat.S_IMODE(st.st_mode):04o}) and cannot be made private ({exc})")
            return None
    return cache


def _fallback(why: str) -> None:
    warnings.warn(f"jit=True: {why}; using interpreted functions", RuntimeWarning, stacklevel=4)


def generated_code(solver: ca.Function, name: str) -> bytes:
    """C code of every function `solver` calls (its oracle and the derivatives it made),
    generated in memory: nothing is written, and the working directory is not changed.
    """
    return _code([solver.oracle(), *(solver.get_function(f) for f in solver.get_function())],
                 name)


def _code(functions: list[ca.Function], name: str) -> bytes:
    gen = ca.CodeGenerator(f"{name}.c")
    for fn in functions:
        gen.add(fn)
    return gen.dump().encode()


def _sha256_file(path: Path) -> str | None:
    """The SHA-256 of a regular file owned by this user and writable by nobody else."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
            return None
        h = hashlib.sha256()
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def verified(library: Path) -> bool:
    """Whether `library` matches the hash stored beside it when it was built (a corrupt,
    truncated or foreign file does not, and is never loaded).
    """
    stamp = library.with_name(library.name + ".sha256")
    try:
        expected = stamp.read_text().strip()
    except OSError:
        return False
    actual = _sha256_file(library)
    return actual is not None and len(expected) == 64 and hmac.compare_digest(actual, expected)


def compiled_source(solver: ca.Function, name: str) -> str | None:
    """Compile `solver`'s functions (cached) and return the shared library's path.

    Parameters
    ----------
    solver : casadi.Function
        A built ``nlpsol``.
    name : str
        A readable stem for the library's file name.

    Returns
    -------
    str or None
        None (with a warning) when no compiler is found, compilation fails, or the cache
        folder is not private (`private_cache_dir`).

    Notes
    -----
    The library is named by the hash of its C code, compiled under a temporary name and
    renamed into place; the SHA-256 of the compiled file is stored beside it
    (``<library>.sha256``) and checked before the library is handed to CasADi, so a file
    that is not the one built here (planted, truncated, corrupt) is rebuilt, never loaded.
    """
    return _compiled(lambda: generated_code(solver, name), name)


def compiled_functions(functions: list[ca.Function], name: str) -> str | None:
    """Compile `functions` into one shared library (cached as `compiled_source` does) and
    return its path, for ``casadi.external(fn.name(), path)``; None (with a warning) when
    that is not possible, the C code of a function that cannot generate it included.
    """
    return _compiled(lambda: _code(functions, name), name)


def _compiled(make_code, name: str) -> str | None:
    compiler = find_compiler()
    if compiler is None:
        warnings.warn("jit=True: no C compiler found (set $CC); using interpreted functions",
                      RuntimeWarning, stacklevel=4)
        return None
    cache = private_cache_dir()
    if cache is None:
        return None
    try:
        code = make_code()
    except RuntimeError as exc:  # a plugin without code generation (qpOASES, say)
        _fallback(f"no C code for it ({str(exc).strip().splitlines()[-1][:200]})")
        return None
    digest = hashlib.sha256(code + " ".join(JIT_FLAGS).encode() + ca.__version__.encode())
    target = cache / f"{name}_{digest.hexdigest()[:16]}.so"
    if verified(target):
        return str(target)
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        c_file = Path(tmp) / f"{name}.c"
        c_file.write_bytes(code)
        tmp_so = Path(tmp) / target.name
        proc = subprocess.run([compiler, *JIT_FLAGS, str(c_file), "-o", str(tmp_so), "-lm"],
                              capture_output=True, text=True, cwd=tmp)
        if proc.returncode != 0:
            warnings.warn(f"jit=True: compilation failed ({proc.stderr.strip()[:300]}); "
                          "using interpreted functions", RuntimeWarning, stacklevel=4)
            return None
        os.chmod(tmp_so, 0o700)
        stamp = Path(tmp) / (target.name + ".sha256")
        stamp.write_text(_sha256_file(tmp_so) or "")
        # atomic: a concurrent build sees all or nothing; a reader that sees a new stamp
        # beside an old file (or the reverse) finds no match and rebuilds
        os.replace(stamp, target.with_name(target.name + ".sha256"))
        os.replace(tmp_so, target)
    if not verified(target):  # replaced under us in between: do not load it
        _fallback(f"the compiled library {target} changed after it was built")
        return None
    return str(target)
