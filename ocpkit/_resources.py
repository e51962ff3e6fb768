"""Memory and time budgets: refuse a size whose estimate does not fit, before any work.

`available_memory` reads what the system can still give (``MemAvailable`` in
``/proc/meminfo``, else the physical memory from ``os.sysconf``); `check_budget` compares an
estimate with it and with a time limit, and raises a `ValueError` that names the argument,
gives the estimate and the limit.
"""

from __future__ import annotations

import os

__all__ = ["TIME_LIMIT", "available_memory", "check_budget", "format_bytes"]

#: The longest build or computation an estimate may announce [s] before it is refused.
TIME_LIMIT = 3600.0


def available_memory() -> int | None:
    """Bytes of memory the system can still give this process, or None when unknown.

    ``MemAvailable`` from ``/proc/meminfo`` (Linux: free memory plus what the page cache can
    release), else the physical memory (``os.sysconf``).
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None
    return int(pages) * int(size) if pages > 0 and size > 0 else None


def format_bytes(n: float) -> str:
    """``n`` bytes as "1.5 GiB", "320 MiB", "12 KiB"."""
    for unit, size in (("TiB", 2.0**40), ("GiB", 2.0**30), ("MiB", 2.0**20), ("KiB", 2.0**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _format_seconds(s: float) -> str:
    if s >= 3600:
        return f"{s / 3600:.3g} h"
    if s >= 60:
        return f"{s / 60:.3g} min"
    return f"{s:.3g} s"


def check_budget(what: str, nbytes: float, seconds: float | None = None,
                 detail: str = "", memory: int | None = None,
                 hint: str = "fewer points") -> None:
    """Refuse `what` if its estimate passes the memory the system has or `TIME_LIMIT`.

    Parameters
    ----------
    what : str
        The sizes, naming the arguments (``"`N` = 2,000,000 x `substeps` = 10"``).
    nbytes : float
        The memory estimate [bytes].
    seconds : float, optional
        The time estimate [s].
    detail : str
        What the estimate counts ("1.2e8 expression nodes"), for the message.
    memory : int, optional
        The memory limit [bytes]; default `available_memory` (no check when unknown).
    hint : str
        What to change, for the message ("a smaller `N`").

    Raises
    ------
    ValueError
        The estimate does not fit: the message gives the estimate and the limit.
    """
    limit = available_memory() if memory is None else memory
    extra = f" ({detail})" if detail else ""
    if limit is not None and nbytes > limit:
        raise ValueError(
            f"{what} is too large: it needs about {format_bytes(nbytes)} of memory{extra}, "
            f"more than the {format_bytes(limit)} available; use {hint}")
    if seconds is not None and seconds > TIME_LIMIT:
        raise ValueError(
            f"{what} is too large: it would take about {_format_seconds(seconds)}{extra}, "
            f"more than the limit of {_format_seconds(TIME_LIMIT)}; use {hint}")
