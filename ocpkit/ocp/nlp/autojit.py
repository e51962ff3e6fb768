"""``jit="auto"`` on a built NLP: solve interpreted, switch to the compiled functions when ready.

The rule (what keeps it cheap where it does not pay):

- nothing happens at build: a built NLP that is never solved costs nothing;
- at the NLP's first solve, if it has at least `MIN_VARIABLES` variables, the cache is
  looked up and a hit is used by that solve; on a miss it runs interpreted, and nothing
  else happens: an NLP solved once never pays for a compiler, and its first solve does
  not share the CPU with one. The look-up's key is the hash of the serialized
  expressions (3-30 ms for P1 at N = 50, by the machine's load), made only where the
  cache folder holds a file of the NLP's name (`ocpkit._casadi.background.FolderWatch`:
  a listing, then an ``os.stat`` a solve while the folder is unchanged); with nothing of
  the name there no key can hit, and the key is made when such a file appears (another
  process's compile) or at the `LAUNCH_AT`-th solve;
- at its `LAUNCH_AT`-th solve (an MPC's re-plan) a detached, niced child starts compiling
  (`ocpkit._casadi.background`) while that solve runs interpreted: a compile takes one
  core for tens of seconds (P1: about 20 s, P3: about 45 s on the 2-core machine this was
  measured on), and on such a machine the solves it runs beside took up to 2-3x longer
  (``benchmarks/default_path.py``: brachistochrone 31 against 7 ms, dae-index1 23 against
  9 ms), so a script that solves a problem a few times never pays for it; an MPC loop, a
  sweep or a multi-start does, and switches within its first minute;
- every later solve polls (one failed ``open`` while not ready) and, once the library is
  there, rebuilds the solver from it as ``jit=True`` does and keeps it;
- no C compiler: interpreted, with one warning per process; ``$OCPKIT_JIT=off``: never;
  ``$OCPKIT_JIT=cached``: a cached library is used, nothing is compiled (a multi-start's
  workers: a compile would take a core from the search).

The compiled functions are the same expressions in C: a solve gives the same iterations
and the same optimum up to round-off.
"""

from __future__ import annotations

import functools
import warnings
import weakref
from collections.abc import Callable
from typing import Any

from ..._casadi.background import BackgroundCompile, FolderWatch, auto_enabled, compiles_allowed
from ..._casadi.jit import compiled_source, generated_code
from ..solvers.quiet import build_nlpsol

__all__ = ["MIN_VARIABLES", "LAUNCH_AT", "AutoJit", "pending_compile", "switch_when_ready",
           "attach_jit", "solver_key"]

#: Below this many variables an NLP is not compiled by ``jit="auto"``: its interpreted
#: solve takes milliseconds, and a compile (about a second of CPU) pays only after
#: hundreds of solves.
MIN_VARIABLES = 100

#: The solve of an NLP (counting from 1) at which ``jit="auto"`` starts its background
#: compile (see the module docstring).
LAUNCH_AT = 10


class AutoJit:
    """The background compile of one NLP: not started, put off (`deferred`), running
    (`job`), or over.
    """

    __slots__ = ("started", "_job", "solves", "_deferred", "_watch")

    def __init__(self) -> None:
        self.started = False
        self._job: BackgroundCompile | None = None
        self.solves = 0  # the solves polled so far
        #: ``() -> BackgroundCompile | None``: the look-up put off (its key not made yet)
        self._deferred: Callable[[], BackgroundCompile | None] | None = None
        self._watch: FolderWatch | None = None

    @property
    def deferred(self) -> bool:
        """Whether the look-up is put off: nothing of the NLP's name is in the cache yet."""
        return self._deferred is not None

    @property
    def job(self) -> BackgroundCompile | None:
        """The background compile (the look-up made now if it was put off), or None."""
        if self._deferred is not None:
            make, self._deferred = self._deferred, None
            self._job = make()
        return self._job

    @job.setter
    def job(self, value: BackgroundCompile | None) -> None:
        self._job, self._deferred = value, None

    def defer(self, make: Callable[[], BackgroundCompile | None], watch: FolderWatch) -> None:
        """Put the look-up `make` off until `watch` sees a file of the name (or `job` is
        asked for).
        """
        self._deferred, self._watch = make, watch

    def may_hit(self) -> bool:
        """Whether a put-off look-up could find something now (a file of the name appeared)."""
        return self._watch is not None and self._watch.seen()


def pending_compile() -> AutoJit | None:
    """What `NLP.compiling` starts with under ``jit="auto"`` (None when ``$OCPKIT_JIT`` is off)."""
    return AutoJit() if auto_enabled() else None


def _options_key(options: object) -> bytes:
    """A canonical text of solver options (sorted at every level)."""
    if isinstance(options, dict):
        return b"{" + b",".join(repr(k).encode() + b":" + _options_key(v)
                                for k, v in sorted(options.items(), key=lambda kv: str(kv[0])))\
            + b"}"
    return repr(options).encode()


def solver_key(nlp: Any) -> bytes:
    """What decides the functions of `nlp`'s solver: its serialized expressions (the
    oracle), its plugin and its options.
    """
    return (nlp.solver.oracle().serialize().encode() + nlp.preset.plugin.encode()
            + _options_key(nlp.options))


def switch_when_ready(nlp: Any) -> bool:
    """Start (at the first solve) or poll the background compile of `nlp` (an `NLP`); once
    the library is ready, rebuild `nlp`'s solvers from it. Never waits.

    Returns
    -------
    bool
        Whether the solvers were switched to the compiled library by this call.
    """
    auto = nlp.compiling
    if auto is None:
        return False
    auto.solves += 1
    launch = auto.solves >= LAUNCH_AT and compiles_allowed()
    if not auto.started:
        auto.started = True
        if nlp.maps.nw < MIN_VARIABLES or nlp.preset is None:
            nlp.compiling = None
            return False
        cache = BackgroundCompile.folder()  # None: no compiler (one warning), no fork
        if cache is None:
            nlp.compiling = None
            return False
        watch = FolderWatch(cache, nlp.solver.name())
        auto.defer(functools.partial(_look_up, weakref.ref(nlp)), watch)
        if watch.seen():  # something of this name is cached: look the key up now
            auto.job  # noqa: B018 - makes the key and looks it up
    elif auto.deferred and (launch or auto.may_hit()):
        auto.job  # noqa: B018 - the key is made now: a compile to start, or a file to find
    if auto.deferred:  # nothing of this name in the cache: no library to find yet
        return False
    if auto.job is not None and launch:
        auto.job.launch()  # from the LAUNCH_AT-th solve on; a no-op once launched
    if auto.job is None:
        nlp.compiling = None
        return False
    library = auto.job.poll()
    if library is None:
        if auto.job.failed:
            nlp.compiling = None
        return False
    nlp.compiling = None
    return _use(nlp, library, "auto")


def _look_up(ref: "weakref.ref[Any]") -> BackgroundCompile | None:
    """`BackgroundCompile.start` of the NLP `ref` refers to, not launched (None if gone)."""
    nlp = ref()
    if nlp is None:
        return None
    name = nlp.solver.name()
    return BackgroundCompile.start(solver_key(nlp), name,
                                   functools.partial(generated_code, nlp.solver, name),
                                   launch=False)


def attach_jit(nlp: Any, jit: bool | str) -> None:
    """Give a freshly built `nlp` (an `NLP` with its `preset`) compiled functions:
    ``True`` compiles them now, waiting (`ocpkit._casadi.jit.compiled_source`);
    ``"auto"`` in the background from its first solve on (`switch_when_ready`).
    """
    if jit == "auto":
        nlp.compiling = pending_compile()
    elif jit is True:
        library = compiled_source(nlp.solver, nlp.solver.name())
        if library is not None:
            _use(nlp, library, "True")


def _use(nlp: Any, library: str, how: str) -> bool:
    """Rebuild `nlp`'s solvers from the compiled `library`; whether that worked."""
    try:
        solver = build_nlpsol(nlp.solver.name(), nlp.preset, library, nlp.options)
    except RuntimeError as exc:  # a library without the functions, say
        warnings.warn(f'jit={how}: the compiled library cannot be used '
                      f"({str(exc).strip().splitlines()[-1][:200]}); using interpreted "
                      "functions", RuntimeWarning, stacklevel=4)
        return False
    nlp.solver, nlp.source = solver, library
    nlp._warm = None
    nlp._calls = {k: v for k, v in nlp._calls.items() if k == "traj"}
    return True  # the warm instance is rebuilt from the library by its next warm start
