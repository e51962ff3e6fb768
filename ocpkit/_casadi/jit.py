"""Optional code generation: compile an NLP's functions with the system C compiler, cached on disk.

`compiled_source` generates C code for every function a built solver needs (in memory,
with ``casadi.CodeGenerator``), compiles it into a shared library named by the hash
of that code, and returns the library's path, which ``casadi.nlpsol`` takes in place of
the symbolic problem. The same problem, built again in another process, finds the library
in the cache and compiles nothing. Without a compiler it warns and returns None, and the
caller keeps the interpreted functions.

The cache is private (a 0700 folder of this user, under folders that nobody else can
rename it in: any other is refused with a warning), and a library is loaded only if its
SHA-256 matches the one stored when it was built. The check and the load use one file
descriptor, never the path twice: the library is opened once (``O_NOFOLLOW``), its bytes
are read from that descriptor and hashed, and what CasADi loads is a private copy of those
very bytes (in a folder of this process inside the cache), so a file swapped in after the
check is never the one loaded. The stored hash is read with a size bound.
"""

from __future__ import annotations

import atexit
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
           "verified", "find_compiler", "JIT_FLAGS", "generated_code", "calls_callback",
           "functions_code",
           "library_path", "build_library", "load_verified"]

JIT_FLAGS = ("-O1", "-fPIC", "-shared")  # -O2 compiles 2-3x longer for ~no gain here


def jit_cache_dir() -> Path:
    """The folder of compiled NLPs: ``$OCPKIT_JIT_CACHE`` or ``~/.cache/ocpkit/jit``."""
    base = os.environ.get("OCPKIT_JIT_CACHE")
    # absolute: the compiler runs in a temporary working folder, where a relative path
    # would name another place
    return (Path(os.path.abspath(os.path.expanduser(base))) if base
            else Path.home() / ".cache" / "ocpkit" / "jit")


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
    unsafe = _unsafe_parent(cache)
    if unsafe is not None:
        _fallback(unsafe)
        return None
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


def _unsafe_parent(cache: Path) -> str | None:
    """Why a folder above `cache` lets someone else replace the cache (it is writable by
    others without the sticky bit, or owned by another user than this one or root), or
    None. Checked on the real path, so a symlinked parent is judged by its target.
    """
    real = Path(os.path.realpath(cache.parent))
    uid = os.getuid()
    for folder in (real, *real.parents):
        try:
            st = os.stat(folder)
        except FileNotFoundError:
            continue  # created below, 0700 by this user
        except OSError as exc:
            return f"the folder {folder} above the cache cannot be checked ({exc})"
        sticky = bool(st.st_mode & stat.S_ISVTX)
        if st.st_mode & 0o022 and not sticky:
            return (f"the folder {folder} above the cache is writable by others (mode "
                    f"{stat.S_IMODE(st.st_mode):04o}, no sticky bit): anyone could swap the "
                    "cache; set $OCPKIT_JIT_CACHE to a folder under a private one")
        if st.st_uid not in (0, uid):
            return (f"the folder {folder} above the cache is owned by uid {st.st_uid}, "
                    f"neither this user (uid {uid}) nor root")
    return None


def _fallback(why: str) -> None:
    warnings.warn(f"jit=True: {why}; using interpreted functions", RuntimeWarning, stacklevel=4)


def generated_code(solver: ca.Function, name: str) -> bytes:
    """C code of every function `solver` calls (its oracle and the derivatives it made),
    generated in memory: nothing is written, and the working directory is not changed.

    A function that calls a Python callback (`calls_callback`: a Hessian given as an option,
    say) has no C code; it is left out, and a solver built from the library takes it from
    the options it was given, as the first one did.
    """
    functions = [solver.oracle(), *(solver.get_function(f) for f in solver.get_function())]
    return _code([fn for fn in functions if not calls_callback(fn)], name)


def calls_callback(fn: ca.Function) -> bool:
    """Whether `fn` is, or calls at any depth, a ``casadi.Callback`` (which has no C code)."""
    if fn.class_name() == "CallbackInternal":
        return True
    try:
        names = fn.get_function()
    except RuntimeError:  # a function that embeds none
        return False
    return any(calls_callback(fn.get_function(n)) for n in names)


def functions_code(functions: list[ca.Function], name: str) -> bytes:
    """C code of `functions`, generated in memory (what `compiled_functions` compiles)."""
    return _code(functions, name)


def _code(functions: list[ca.Function], name: str) -> bytes:
    gen = ca.CodeGenerator(f"{name}.c")
    for fn in functions:
        gen.add(fn)
    return gen.dump().encode()


_MAX_LIBRARY_BYTES = 1 << 30  # 1 GiB: far above any generated NLP library
_STAMP_BYTES = 128  # a hex SHA-256 and a newline, with room to spare


def _read_own_file(path: Path, limit: int) -> bytes | None:
    """The bytes of `path`, read from one descriptor opened without following a symlink:
    a regular file owned by this user, writable by nobody else, of at most `limit` bytes;
    else None.
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if (not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022
                or st.st_size > limit):
            return None
        data = f.read(limit + 1)
    return data if len(data) <= limit else None


def _sha256_file(path: Path) -> str | None:
    """The SHA-256 of a regular file owned by this user and writable by nobody else."""
    data = _read_own_file(path, _MAX_LIBRARY_BYTES)
    return None if data is None else hashlib.sha256(data).hexdigest()


def _stamp(library: Path) -> str | None:
    """The hash stored beside `library`, read with a size bound (a link to ``/dev/zero``
    or a huge file is no stamp).
    """
    data = _read_own_file(library.with_name(library.name + ".sha256"), _STAMP_BYTES)
    if data is None:
        return None
    text = data.decode("ascii", errors="replace").strip()
    return text if len(text) == 64 else None


def _verified_bytes(library: Path) -> bytes | None:
    """The bytes of `library` (read once, from one descriptor) if they match its stamp."""
    expected = _stamp(library)
    if expected is None:
        return None
    data = _read_own_file(library, _MAX_LIBRARY_BYTES)
    if data is None or not hmac.compare_digest(hashlib.sha256(data).hexdigest(), expected):
        return None
    return data


def verified(library: Path) -> bool:
    """Whether `library` matches the hash stored beside it when it was built (a corrupt,
    truncated or foreign file does not, and is never loaded).
    """
    return _verified_bytes(library) is not None


def _private_copy(cache: Path, name: str, data: bytes) -> str:
    """Write the checked bytes `data` to a new file in this process's own folder inside
    `cache` (made with ``mkdtemp``: 0700, a fresh name; removed at exit) and return its
    path, the one CasADi loads: nobody else can write there, and nothing was read twice.
    """
    folder = tempfile.mkdtemp(prefix=f"loaded-{os.getpid()}-", dir=cache)
    atexit.register(shutil.rmtree, folder, True)
    path = os.path.join(folder, name)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0),
                 0o700)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    return path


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


def library_path(cache: Path, name: str, code: bytes) -> Path:
    """Where the library of the C `code` lives in `cache`: named by the hash of the code,
    the compiler flags (`JIT_FLAGS`) and the CasADi version.
    """
    digest = hashlib.sha256(code + " ".join(JIT_FLAGS).encode() + ca.__version__.encode())
    return cache / f"{name}_{digest.hexdigest()[:16]}.so"


def build_library(compiler: str, code: bytes, target: Path) -> str | None:
    """Compile the C `code` into `target` (in a temporary folder beside it, renamed into
    place with its SHA-256 stamp); the compiler's message on failure, else None.
    """
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        c_file = Path(tmp) / (target.stem + ".c")
        c_file.write_bytes(code)
        tmp_so = Path(tmp) / target.name
        proc = subprocess.run([compiler, *JIT_FLAGS, str(c_file), "-o", str(tmp_so), "-lm"],
                              capture_output=True, text=True, cwd=tmp)
        if proc.returncode != 0:
            return proc.stderr.strip()[:300]
        os.chmod(tmp_so, 0o700)
        stamp = Path(tmp) / (target.name + ".sha256")
        stamp.write_text(_sha256_file(tmp_so) or "")
        # atomic: a concurrent build sees all or nothing; a reader that sees a new stamp
        # beside an old file (or the reverse) finds no match and rebuilds
        os.replace(stamp, target.with_name(target.name + ".sha256"))
        os.replace(tmp_so, target)
    return None


def load_verified(cache: Path, target: Path) -> str | None:
    """The path of a private copy of `target` if its bytes match its stamp, else None."""
    data = _verified_bytes(target)
    return None if data is None else _private_copy(cache, target.name, data)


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
    target = library_path(cache, name, code)
    data = _verified_bytes(target)
    if data is not None:
        return _private_copy(cache, target.name, data)
    failure = build_library(compiler, code, target)
    if failure is not None:
        warnings.warn(f"jit=True: compilation failed ({failure}); "
                      "using interpreted functions", RuntimeWarning, stacklevel=4)
        return None
    data = _verified_bytes(target)
    if data is None:  # replaced under us in between: do not load it
        _fallback(f"the compiled library {target} changed after it was built")
        return None
    return _private_copy(cache, target.name, data)
