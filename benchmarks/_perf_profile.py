"""Where a loop of re-solves spends its CPU time, by shared object, sampled with Linux ``perf``.

IPOPT's own timing statistics undercount its linear algebra: on P1 they put MUMPS's
factorizations and back solves at about 2 ms of an 11 ms re-solve, while a sampling profile
of the same loop finds MUMPS and BLAS in about 40 % of the samples (MUMPS's per-solve
set-up, its structure save/restore and its sort indices run outside IPOPT's timers). So the
breakdown of `default_path.py` samples instead, where ``perf`` is on the machine:

1. a child process builds the problem and solves it once (not sampled), then waits;
2. ``perf record -p PID`` attaches, the child runs ``loops`` re-solves and exits;
3. ``perf report --sort dso,sym`` is read and every sample counted in one category
   (`CATEGORIES`, first match of the shared object and symbol).

Without ``perf`` (or with ``perf_event_paranoid`` above 2) `sampled_breakdown` returns None
and the caller keeps its timer-based breakdown.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

#: (category, shared-object pattern, symbol pattern): the first row that matches a sample.
CATEGORIES: tuple[tuple[str, str, str], ...] = (
    ("linear algebra", r"mumps|openblas|blasfeo|lapack|gfortran|hsl|spral", r""),
    ("functions", r"libcasadi\.so", r"SXFunction::eval|MXFunction::eval|casadi_"),
    ("functions", r"libm\.so|libm-", r""),
    ("functions", r"^ocp_\w+_[0-9a-f]{16}\.so", r""),  # compiled (jit) libraries
    ("solver", r"libipopt|fatrop|hpipm|libcasadi_nlpsol|libcasadi_conic", r""),
    ("solver", r"libcasadi\.so", r""),  # CasADi's solver interfaces and buffers
    ("memory", r"libc\.so|libc-", r"malloc|free|_int_|unlink_chunk|consolidate|tcache"),
    ("python", r"python|_multiarray|_casadi\.so|numpy", r""),
    ("other", r"", r""),
)

_CHILD = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {bench!r})
    from _users import USERS
    make, make_tr = USERS[{name!r}]
    ocp, tr = make(), make_tr()
    ocp.solve(tr)
    sys.stdout.write("ready\\n"); sys.stdout.flush()
    sys.stdin.readline()
    t0 = time.perf_counter()
    for _ in range({loops}):
        ocp.solve(tr)
    sys.stdout.write(f"{{(time.perf_counter() - t0) / {loops}!r}}\\n"); sys.stdout.flush()
""")


def perf_available() -> bool:
    """Whether ``perf`` is installed and may sample this user's processes."""
    if shutil.which("perf") is None:
        return False
    try:
        level = int(Path("/proc/sys/kernel/perf_event_paranoid").read_text().strip())
    except (OSError, ValueError):
        return False
    return level <= 2


def classify(dso: str, symbol: str) -> str:
    """The `CATEGORIES` name of one sample's shared object and symbol."""
    for name, dso_pat, sym_pat in CATEGORIES:
        if re.search(dso_pat, dso) and re.search(sym_pat, symbol):
            return name
    return "other"


def parse_report(text: str) -> dict[str, float]:
    """Percent of the samples per category, from ``perf report --sort dso,sym`` text."""
    out: dict[str, float] = {}
    for line in text.splitlines():
        m = re.match(r"^\s*([\d.]+)%\s+(\S+)\s+\[[.k]\]\s+(.*)$", line)
        if m is None:
            continue
        cat = classify(m.group(2), m.group(3))
        out[cat] = out.get(cat, 0.0) + float(m.group(1))
    return out


def sampled_breakdown(name: str, loops: int = 300, env: dict[str, str] | None = None
                      ) -> tuple[float, dict[str, float]] | None:
    """``(seconds per re-solve, percent per category)`` of `loops` default-path re-solves
    of the users' problem `name`, or None where ``perf`` cannot sample.
    """
    if not perf_available():
        return None
    bench = str(Path(__file__).resolve().parent)
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        child = subprocess.Popen(
            [sys.executable, "-c", _CHILD.format(bench=bench, name=name, loops=loops)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
            env={**os.environ, **(env or {})})
        assert child.stdin is not None and child.stdout is not None
        try:
            if child.stdout.readline().strip() != "ready":
                return None
            rec = subprocess.Popen(["perf", "record", "-F", "2999", "-p", str(child.pid),
                                    "-o", data], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
            time.sleep(0.3)  # perf attaches
            child.stdin.write("go\n")
            child.stdin.flush()
            per_solve = float(child.stdout.readline())
            child.wait(60)
            rec.wait(60)
        finally:
            if child.poll() is None:
                child.kill()
                child.wait()
        rep = subprocess.run(["perf", "report", "-i", data, "--no-children", "--sort",
                              "dso,sym", "-g", "none", "--stdio"], capture_output=True,
                             text=True, timeout=120)
    parts = parse_report(rep.stdout)
    if not parts:
        return None
    total = sum(parts.values())
    return per_solve, {k: 100.0 * v / total for k, v in parts.items()}
