"""``jit="auto"`` on a built NLP: solve interpreted, switch to the compiled functions when ready.

The rule (what keeps it cheap where it does not pay):

- nothing happens at build: a built NLP that is never solved costs nothing;
- at the NLP's first solve, if it has at least `MIN_VARIABLES` variables, the cache is
  looked up (the hash of the serialized expressions: 10-50 ms) and a hit is used by that
  solve; on a miss it runs interpreted, and nothing else happens: an NLP solved once
  never pays for a compiler, and its first solve does not share the CPU with one;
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
from typing import Any

from ..._casadi.background import BackgroundCompile, auto_enabled, compiles_allowed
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
    """The background compile of one NLP: not started, running (`job`), or over."""

    __slots__ = ("started", "job", "solves")

    def __init__(self) -> None:
        self.started = False
        self.job: BackgroundCompile | None = None
        self.solves = 0  # the solves polled so far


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
    if not auto.started:
        auto.started = True
        if nlp.maps.nw < MIN_VARIABLES or nlp.preset is None:
            nlp.compiling = None
            return False
        auto.job = BackgroundCompile.start(solver_key(nlp), nlp.solver.name(),
                                           functools.partial(generated_code, nlp.solver,
                                                             nlp.solver.name()), launch=False)
    elif auto.job is not None and auto.solves >= LAUNCH_AT and compiles_allowed():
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
