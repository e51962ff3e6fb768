"""Building a CasADi ``nlpsol`` without the qpOASES banner.

qpOASES prints its copyright notice (ten lines, through CasADi to ``sys.stdout``) every time
a QP solver object is created, whatever its ``printLevel``: sqpmethod creates them
(`Solver.banner`) when it is built and again for each new call memory (the first call
through a buffer). `no_banner` captures what is printed meanwhile and passes on everything
else, so a user who asks for output (``print_header=True``, say) still gets it.
"""

from __future__ import annotations

import contextlib
import io
import re
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import casadi as ca

if TYPE_CHECKING:
    from .base import Solver

__all__ = ["build_nlpsol", "no_banner", "strip_banner"]

_BANNER = re.compile(
    r"\n?qpOASES -- An Implementation of the Online Active Set Strategy\..*?"
    r"See the GNU Lesser General Public License for more details\.\n\n?",
    re.DOTALL,
)


def strip_banner(text: str) -> str:
    """`text` without qpOASES's copyright notices."""
    return _BANNER.sub("", text)


@contextlib.contextmanager
def no_banner(active: bool = True) -> Iterator[None]:
    """Capture ``sys.stdout`` (if `active`) and pass it on without qpOASES's banner."""
    if not active:
        yield
        return
    buffer = io.StringIO()
    try:
        with contextlib.redirect_stdout(buffer):
            yield
    finally:
        rest = strip_banner(buffer.getvalue())
        if rest.strip():
            sys.stdout.write(rest)


def build_nlpsol(name: str, solver: "Solver", source: Any, options: dict) -> ca.Function:
    """``casadi.nlpsol(name, solver.plugin, source, options)``, quiet about qpOASES's banner
    for a solver that prints it (`Solver.banner`).
    """
    with no_banner(solver.banner):
        return ca.nlpsol(name, solver.plugin, source, options)
