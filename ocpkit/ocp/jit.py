"""Optional code generation: compile an NLP's functions with the system C compiler, cached on disk.

`compiled_source` generates C code for every function a built solver needs
(``Function.generate_dependencies``), compiles it into a shared library named by the hash
of that code, and returns the library's path, which ``casadi.nlpsol`` takes in place of
the symbolic problem. The same problem, built again in another process, finds the library
in the cache and compiles nothing. Without a compiler it warns and returns None, and the
caller keeps the interpreted functions.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["compiled_source", "jit_cache_dir", "find_compiler", "JIT_FLAGS"]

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
        None (with a warning) when no compiler is found or compilation fails.
    """
    compiler = find_compiler()
    if compiler is None:
        warnings.warn("jit=True: no C compiler found (set $CC); using interpreted functions",
                      RuntimeWarning, stacklevel=3)
        return None
    cache = jit_cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        c_file = Path(tmp) / f"{name}.c"
        cwd = os.getcwd()
        try:
            os.chdir(tmp)  # generate_dependencies writes next to the working directory
            solver.generate_dependencies(c_file.name)
        finally:
            os.chdir(cwd)
        code = c_file.read_bytes()
        digest = hashlib.sha256(code + " ".join(JIT_FLAGS).encode() + ca.__version__.encode())
        target = cache / f"{name}_{digest.hexdigest()[:16]}.so"
        if target.exists():
            return str(target)
        tmp_so = Path(tmp) / target.name
        proc = subprocess.run([compiler, *JIT_FLAGS, str(c_file), "-o", str(tmp_so), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            warnings.warn(f"jit=True: compilation failed ({proc.stderr.strip()[:300]}); "
                          "using interpreted functions", RuntimeWarning, stacklevel=3)
            return None
        os.replace(tmp_so, target)  # atomic: a concurrent build sees all or nothing
    return str(target)
