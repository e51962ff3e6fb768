"""Compiling without waiting (``jit="auto"``): a detached child compiles into the JIT cache.

`BackgroundCompile.start` looks functions up in the cache of `ocpkit._casadi.jit` by an
index key and, if they are not there, forks a child that generates their C code,
compiles it (niced, in its own session, its output to ``/dev/null``) and renames the
library into the cache, where `BackgroundCompile.poll` finds it without waiting. The
parent does only what is cheap: the index key (its caller's bytes that decide the
functions, an NLP's serialized expressions ``solver.oracle()`` say: a few ms, where
generating the C code takes as long as a solve), hashed, and one ``fork``. The cache's
rules hold: the private 0700 folder, the library named by the hash of its C code, the
compiler flags and the CasADi version (the name ``jit=True`` gives it too, so either finds
the other's library), its SHA-256 stamp, loaded from a checked private copy. The index
key names a small file (``<name>_<key>.ref``) that holds the library's file name once it
is built.

One compile per key at a time, across processes (multi-start workers build the same
NLP): a lock file ``<name>_<key>.lock`` made with ``O_EXCL`` holds the child's pid; the
others wait for the ``.ref``. A lock whose child is gone or that is older than
`LOCK_STALE_S` is taken over. A compile that fails (no C code for a function: a
CVODES integrator, say; a compiler error) leaves a note ``<name>_<key>.failed`` saying
why: that key is not compiled again (interpreted, one warning), until the note is
deleted. The compiler is forked twice (a grandchild, adopted by the system at once): it is
never a zombie of the parent, and one that outlives its parent finishes its compile into
the cache and ends.

`FolderWatch` tells, for an os.stat while the folder is unchanged, whether the folder holds
any file of a name, so that a caller can put making its key off while nothing of that
name can be found (``jit="auto"``'s first solve on an empty cache).

``$OCPKIT_JIT=off`` (also ``0``, ``false``, ``no``) turns ``jit="auto"`` into
``jit=False`` for the process (the test suite sets it); ``jit=True`` still compiles.
``$OCPKIT_JIT=cached`` keeps the look-up (a library already in the cache is used) but starts
no compile: a multi-start's workers run so, a compile would take a core from the search.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import re
import signal
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from . import jit

__all__ = ["BackgroundCompile", "FolderWatch", "auto_enabled", "compiles_allowed", "JIT_ENV",
           "JIT_CACHED", "LOCK_STALE_S", "warn_once"]

JIT_ENV = "OCPKIT_JIT"
#: The value of ``$OCPKIT_JIT`` that uses cached libraries and compiles nothing.
JIT_CACHED = "cached"
_OFF = frozenset({"off", "0", "false", "no"})
#: Seconds after which a lock file is taken to be left over by a compile that died.
LOCK_STALE_S = 600.0
_REF_BYTES = 256
_NOTE_BYTES = 600
_LIBRARY_NAME = re.compile(r"[A-Za-z0-9_.-]{1,200}\.so")


def auto_enabled() -> bool:
    """Whether ``jit="auto"`` compiles at all: not when ``$OCPKIT_JIT`` is ``off``."""
    return os.environ.get(JIT_ENV, "").strip().lower() not in _OFF


def compiles_allowed() -> bool:
    """Whether ``jit="auto"`` may start a background compile: not when ``$OCPKIT_JIT`` is
    ``cached`` (or ``off``).
    """
    return auto_enabled() and os.environ.get(JIT_ENV, "").strip().lower() != JIT_CACHED


@functools.cache
def warn_once(message: str) -> None:
    """Warn with `message` once per process (a `RuntimeWarning`)."""
    warnings.warn(message, RuntimeWarning, stacklevel=5)


class BackgroundCompile:
    """The library of one solver, compiled by a detached child; `poll` never waits.

    Attributes
    ----------
    ref : pathlib.Path
        The index file that names the library once it is built.
    forked : int
        How many compiling children this object started (0: the library was there, or
        another process compiles it).
    launched : bool
        Whether `launch` ran (a compile was started or found running).
    failed : bool
        The compile ended without a library (`poll` then returns None for good).
    """

    __slots__ = ("cache", "ref", "lock", "forked", "failed", "launched", "_make_code", "_name",
                 "_compiler", "_ready")

    def __init__(self, cache: Path, ref: Path, make_code: Callable[[], bytes], name: str,
                 compiler: str) -> None:
        self.cache, self.ref = cache, ref
        self.lock = ref.with_suffix(".lock")
        self.forked = 0
        self.failed = False
        self.launched = False
        self._ready: str | None = None
        self._make_code, self._name, self._compiler = make_code, name, compiler

    @classmethod
    def start(cls, key: bytes, name: str, make_code: Callable[[], bytes], *,
              launch: bool = True) -> BackgroundCompile | None:
        """Look the library of `key` up in the cache, and start compiling it if it is not there
        (unless not `launch`: then `launch` starts it later).

        Parameters
        ----------
        key : bytes
            What decides the functions (their serialized expressions, the options they
            were made with); hashed with `name`, the CasADi version and the flags.
        name : str
            A readable stem for the file names.
        make_code : callable () -> bytes
            Their C code (`ocpkit._casadi.jit.generated_code`, say): called in the child.
        launch : bool, optional
            Fork the compiling child now on a miss (default), or leave it to `launch`.

        Returns
        -------
        BackgroundCompile or None
            None (with one warning per process) without a C compiler, without ``fork``, or
            when the cache folder is not private (`ocpkit._casadi.jit.private_cache_dir`).
        """
        where = cls._where()
        if where is None:
            return None
        cache, compiler = where
        digest = hashlib.sha256(key)
        digest.update(name.encode() + ca.__version__.encode())
        digest.update(" ".join(jit.JIT_FLAGS).encode())
        job = cls(cache, cache / f"{name}_{digest.hexdigest()[:24]}.ref", make_code, name,
                  compiler)
        if job._load() is None and job._known_failure():
            return job
        if job._ready is None and launch:
            job.launch()
        return job

    @staticmethod
    def _where() -> tuple[Path, str] | None:
        """``(cache folder, compiler)``, or None (with one warning per process) without a C
        compiler, without ``fork``, or when the folder is not private.
        """
        compiler = jit.find_compiler()
        if compiler is None:
            warn_once('jit="auto": no C compiler found (set $CC); using interpreted functions')
            return None
        if not hasattr(os, "fork"):
            warn_once('jit="auto": no fork() on this platform; using interpreted functions '
                      "(jit=True compiles, waiting)")
            return None
        cache = jit.private_cache_dir()
        return None if cache is None else (cache, compiler)

    @classmethod
    def folder(cls) -> Path | None:
        """The private cache folder `start` would use, or None where `start` returns None
        (the same warnings): for a caller that looks at the folder before making a key.
        """
        where = cls._where()
        return None if where is None else where[0]

    def _known_failure(self) -> bool:
        """Whether a compile of this key failed before (its ``.failed`` note, which says
        why): then it is not tried again (delete the note to retry), and `failed` is set.
        """
        data = jit._read_own_file(self.ref.with_suffix(".failed"), _NOTE_BYTES)
        if data is None:
            return False
        self.failed = True
        why = data.decode("utf-8", errors="replace").strip()
        warn_once(f'jit="auto": {self._name} could not be compiled ({why}; noted in '
                  f"{self.ref.with_suffix('.failed')}); using interpreted functions")
        return True

    def launch(self) -> None:
        """Fork the compiling child unless the library is there or a compile is running."""
        if not self.launched and self._ready is None:
            self.launched = True
            self._launch()

    def poll(self) -> str | None:
        """The path of a checked private copy of the library if it is ready, else None
        (still compiling, or `failed`). Costs a failed ``open`` and an ``lstat`` while not
        ready.
        """
        if self._ready is not None or self.failed:
            return self._ready
        path = self._load()
        if path is not None or not self.launched:
            return path
        if self._stale():  # the compile ended (or its process died) without a library
            path = self._load()  # published just before the lock went?
            if path is None and self.forked:
                self._known_failure()
                self.failed = True  # ours failed: interpreted for good
            elif path is None:
                self._launch()  # another process's compile died: take it over
        return path

    def wait(self, timeout: float) -> str | None:
        """`launch`, then `poll` until the library is ready or `timeout` seconds have passed
        (for tests and benchmarks; a solve never waits).
        """
        self.launch()
        end = time.monotonic() + timeout
        while True:
            path = self.poll()
            if path is not None or self.failed or time.monotonic() > end:
                return path
            time.sleep(0.02)

    def _load(self) -> str | None:
        data = jit._read_own_file(self.ref, _REF_BYTES)
        if data is None:
            return None
        name = data.decode("ascii", errors="replace").strip()
        if not _LIBRARY_NAME.fullmatch(name):
            return None
        self._ready = jit.load_verified(self.cache, self.cache / name)
        return self._ready

    def _stale(self) -> bool:
        """Whether no live compile holds the lock (none there, its pid gone, or too old)."""
        try:
            st = os.lstat(self.lock)
        except FileNotFoundError:
            return True
        if time.time() - st.st_mtime > LOCK_STALE_S:
            return True
        data = jit._read_own_file(self.lock, 32)
        text = data.decode("ascii", errors="replace").strip() if data else ""
        if not text.isdigit():
            return False  # just made, the pid not written yet
        try:
            os.kill(int(text), 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False

    def _launch(self) -> None:
        """Take the lock and fork the compiling child; nothing if another compile holds it."""
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
        try:
            fd = os.open(self.lock, flags, 0o600)
        except FileExistsError:
            if not self._stale():
                return
            try:
                os.unlink(self.lock)
                fd = os.open(self.lock, flags, 0o600)
            except OSError:  # another process took it over first
                return
        # Fork twice: the compiler is a grandchild, adopted by the system at once, so it is
        # never left as a zombie of this process, however long this process lives.
        pid = os.fork()
        if pid == 0:  # the intermediate child: fork the compiler and exit
            try:
                if os.fork() == 0:
                    _compile_child(self._make_code, self._name, self.cache, self.ref,
                                   self.lock, self._compiler, fd)  # never returns
            except OSError:
                with contextlib.suppress(OSError):
                    os.unlink(self.lock)
            os._exit(0)
        os.close(fd)
        os.waitpid(pid, 0)  # the intermediate child exits right after its fork
        self.forked += 1


class FolderWatch:
    """Whether a cache folder holds anything of one name (a library, its ``.ref``, a lock
    or a ``.failed`` note: every file `BackgroundCompile` makes for a name starts with
    ``<name>_``), looked at again only when the folder changed.

    Where nothing of the name is there, no key of that name can be in the cache: a caller
    can put making its key off (`ocpkit.ocp.nlp.autojit`: the hash of an NLP's serialized
    expressions) until something appears or it wants to compile.
    """

    __slots__ = ("cache", "prefix", "_stamp")

    #: A folder changed within this many seconds [s] is listed again even if its
    #: modification time looks the same (coarse timestamps on some file systems).
    FRESH_S = 2.0

    def __init__(self, cache: Path, name: str) -> None:
        self.cache, self.prefix = cache, f"{name}_"
        self._stamp: int | None = None  # the folder's mtime [ns] when last listed empty

    def seen(self) -> bool:
        """Whether the folder holds a file of this name (an ``os.stat`` while unchanged)."""
        try:
            stamp = os.stat(self.cache).st_mtime_ns
        except OSError:
            return False
        if stamp == self._stamp and time.time_ns() - stamp > self.FRESH_S * 1e9:
            return False
        try:
            with os.scandir(self.cache) as entries:
                found = any(e.name.startswith(self.prefix) for e in entries)
        except OSError:
            return False
        self._stamp = None if found else stamp
        return found


def _publish(path: Path, text: str) -> None:
    """Write `text` to `path` atomically (a temporary file of this process, renamed)."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.chmod(tmp, 0o600)
    os.replace(tmp, path)


def _compile_child(make_code: Callable[[], bytes], name: str, cache: Path, ref: Path,
                   lock: Path, compiler: str, lock_fd: int) -> None:
    """In the forked compiler: note its pid in the lock, generate, compile, publish the
    ``.ref``, drop the lock, exit (``os._exit``: none of the parent's exit handlers or
    buffers run here).
    """
    status, why = 1, "no library"
    try:
        os.write(lock_fd, str(os.getpid()).encode())
        os.close(lock_fd)
        os.setsid()  # the parent's Ctrl-C is not ours: a compile started finishes
        # ... but not forever: a child stuck (on a lock some thread of the parent held at
        # the fork, say) is ended by the alarm, when its lock counts as stale anyway
        signal.alarm(int(LOCK_STALE_S))
        devnull = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(devnull, fd)
        os.nice(10)
        warnings.simplefilter("ignore")
        code = make_code()
        target = jit.library_path(cache, name, code)
        failure = None if jit.verified(target) else jit.build_library(compiler, code, target)
        if failure is None:
            _publish(ref, target.name)
            status = 0
        else:
            why = f"the compiler failed: {failure}"
    except Exception as exc:  # noqa: BLE001 - the parent reads the note, not a traceback
        status, why = 2, f"{type(exc).__name__}: {(str(exc).strip().splitlines() or [''])[-1]}"
    finally:
        if status:
            with contextlib.suppress(OSError):
                _publish(ref.with_suffix(".failed"), why[:_NOTE_BYTES - 40])
        try:
            os.unlink(lock)
        except OSError:
            status = max(status, 3)
        os._exit(status)
