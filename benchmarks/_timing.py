"""Timing helpers for the benchmark scripts: BLAS thread pinning, repeats, medians, tables.

This module imports nothing but the standard library at import time, so that a script can
import it and call :func:`pin_blas_env` *before* numpy (and with it OpenBLAS) is loaded: the
OpenBLAS thread count is read from the environment when the library loads. Timing uses
``time.perf_counter``; a measurement is the median of several repeats taken in one run.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import statistics
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = [
    "BLAS_ENV_VARS",
    "pin_blas_env",
    "blas_threads",
    "blas_report",
    "repeat",
    "median",
    "ratio",
    "fmt_time",
    "format_table",
    "loglog_slope",
]

BLAS_ENV_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

# Entry points of the OpenBLAS builds that numpy and scipy wheels bundle (plain, 32-bit
# and 64-bit integer symbol suffixes).
_SET_NAMES = (
    "openblas_set_num_threads",
    "scipy_openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "openblas_set_num_threads64_",
)
_GET_NAMES = tuple(name.replace("set_", "get_") for name in _SET_NAMES)


def pin_blas_env(threads: int = 1) -> dict[str, str]:
    """Set the BLAS thread variables unless the user already set them.

    Call this before numpy is imported; afterwards it has no effect on a loaded OpenBLAS.

    Parameters
    ----------
    threads : int, optional
        Thread count to request (default 1, the homework's fastest setting here).

    Returns
    -------
    dict of str to str
        The values of :data:`BLAS_ENV_VARS` now in the environment.
    """
    for name in BLAS_ENV_VARS:
        os.environ.setdefault(name, str(threads))
    return {name: os.environ[name] for name in BLAS_ENV_VARS}


def _openblas_libraries() -> list[ctypes.CDLL]:
    """OpenBLAS shared libraries loaded into this process (Linux: from /proc/self/maps)."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.lower()}
    except OSError:
        return []
    libs = []
    for path in sorted(paths):
        if os.path.isfile(path):
            with contextlib.suppress(OSError):
                libs.append(ctypes.CDLL(path))
    return libs


def _first_symbol(lib: ctypes.CDLL, names: Sequence[str]) -> Any:
    for name in names:
        fn = getattr(lib, name, None)
        if fn is not None:
            return fn
    return None


@contextlib.contextmanager
def blas_threads(threads: int = 1) -> Iterator[str]:
    """Limit the loaded BLAS libraries to ``threads`` threads inside a ``with`` block.

    Uses ``threadpoolctl`` when it is installed, otherwise calls OpenBLAS's own
    ``*_set_num_threads`` through ctypes on every loaded OpenBLAS, and restores the previous
    counts on exit. Yields a short description of what was done.
    """
    try:
        import threadpoolctl
    except ImportError:
        threadpoolctl = None
    if threadpoolctl is not None:
        with threadpoolctl.threadpool_limits(limits=threads, user_api="blas"):
            yield f"threadpoolctl limit {threads}"
        return
    restore = []
    for lib in _openblas_libraries():
        setter, getter = _first_symbol(lib, _SET_NAMES), _first_symbol(lib, _GET_NAMES)
        if setter is None or getter is None:
            continue
        restore.append((setter, int(getter())))
        setter(ctypes.c_int(threads))
    try:
        yield f"ctypes openblas_set_num_threads({threads}) on {len(restore)} OpenBLAS libraries"
    finally:
        for setter, previous in restore:
            setter(ctypes.c_int(previous))


def blas_report() -> str:
    """One line saying which BLAS threading this process runs with (call after numpy loads)."""
    env = ", ".join(f"{name}={os.environ.get(name, 'unset')}" for name in BLAS_ENV_VARS)
    counts = []
    for lib in _openblas_libraries():
        getter = _first_symbol(lib, _GET_NAMES)
        if getter is not None:
            counts.append(f"{os.path.basename(lib._name)}: {int(getter())} threads")
    loaded = "; ".join(counts) if counts else "no OpenBLAS found loaded"
    return f"BLAS threading: {env} ({loaded}); {os.cpu_count()} CPUs"


def repeat(fn: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    """Call ``fn`` ``repeats`` times; return the wall times [s] and the last return value."""
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return times, value


def median(times: Sequence[float] | None) -> float | None:
    """Median of ``times``, or None for no measurement."""
    return statistics.median(times) if times else None


def ratio(value: float | None, reference: float | None) -> str:
    """``value / reference`` formatted as ``"12.3x"``, or ``"—"`` if either is missing."""
    if value is None or reference is None or reference <= 0:
        return "—"
    r = value / reference
    return f"{r:.3g}x" if r < 1000 else f"{r:.0f}x"


def fmt_time(seconds: float | None) -> str:
    """A time in the most readable unit (``"3.9 ms"``), or ``"—"`` for no measurement."""
    if seconds is None:
        return "—"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.0f} µs"
    if seconds < 1.0:
        return f"{seconds * 1e3:.3g} ms"
    return f"{seconds:.3g} s"


def format_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A plain-text table: a header, a rule, and the rows, columns padded to fit.

    Parameters
    ----------
    headers : sequence of str, length k
        Column titles.
    rows : sequence of sequences, each of length k
        Cell values, formatted with ``str``.
    """
    cells = [[str(c) for c in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def loglog_slope(xs: Sequence[float], ys: Sequence[float]) -> float:
    """Least-squares slope of ``log(y)`` against ``log(x)``: the growth exponent of y in x.

    Parameters
    ----------
    xs, ys : sequences of positive floats, same length >= 2
        The points; the slope is fitted to their logarithms.
    """
    if len(xs) != len(ys) or len(xs) < 2:
        raise ValueError(f"`xs` and `ys` must have one length >= 2, got {len(xs)} and {len(ys)}")
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    sxx = sum((a - mx) ** 2 for a in lx)
    if sxx == 0:
        raise ValueError("`xs` must not all be equal")
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sxx
