"""Checks of the ``ocpkit solve`` and ``ocpkit bench`` arguments, before anything runs.

An option that does not apply to the chosen problem or method is an error (it would
otherwise be ignored silently), and so is a value outside its range. Each check raises
`OCPDefinitionError` (or the library's own error) naming the option, what it expects and
what it got; the command prints the message and exits with status 2.
"""

from __future__ import annotations

import argparse
import math
import re
import socket
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .errors import OCPDefinitionError

__all__ = ["SOLVE_DEFAULTS", "check_solve_args", "check_bench_cases", "check_out_folder",
           "check_scheduler"]

#: The defaults of the ``ocpkit solve`` options that apply to some choices only. The parser
#: leaves them None so that `check_solve_args` can tell a given option from a default.
SOLVE_DEFAULTS: Mapping[str, Any] = {"alpha": 1.0, "side": "right", "degree": 3, "scheme": "radau"}

# option -> (the argument it depends on, the choices it applies to, what it is); a method
# option applies to the registered transcriptions that take it (`_method_choices`).
_APPLIES: dict[str, tuple[str, tuple[str, ...] | None, str]] = {
    "alpha": ("problem", ("unicycle",), "P1's weight on time"),
    "side": ("problem", ("unicycle",), "P1's initial guess"),
    "integrator": ("method", None, "the shooting integrator"),
    "degree": ("method", None, "the collocation degree"),
    "scheme": ("method", None, "the collocation points"),
}


def _method_choices(option: str) -> tuple[str, ...]:
    """The registered transcriptions that take `option` (it is among their defaults)."""
    from .ocp.transcriptions.registry import TRANSCRIPTIONS

    return tuple(name for name, m in TRANSCRIPTIONS.items() if option in m.defaults)

def check_solve_args(args: argparse.Namespace) -> argparse.Namespace:
    """Refuse `ocpkit solve` options that do not apply; fill in the defaults of the others.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by ``ocpkit.cli.build_parser``: ``problem``, ``method``, and ``alpha``,
        ``side``, ``integrator``, ``degree``, ``scheme`` (None when not given).

    Returns
    -------
    argparse.Namespace
        `args`, with the defaults of `SOLVE_DEFAULTS` in place of None.

    Raises
    ------
    OCPDefinitionError
        An option given for a problem or method it does not apply to, or ``--alpha`` not a
        finite number > 0.
    """
    for option, (key, choices, what) in _APPLIES.items():
        choices = _method_choices(option) if choices is None else choices
        chosen = getattr(args, key)
        if getattr(args, option) is not None and chosen not in choices:
            where = " or ".join(choices)
            raise OCPDefinitionError(
                f"`--{option}` ({what}) applies to {key} {where} only, got {key} {chosen!r}")
    for option, default in SOLVE_DEFAULTS.items():
        if getattr(args, option) is None:
            setattr(args, option, default)
    if not (math.isfinite(args.alpha) and args.alpha > 0):
        raise OCPDefinitionError(
            f"`--alpha` must be a finite number > 0 (P1's weight on time: the time term of "
            f"the cost is alpha * tf), got {args.alpha}")
    plot = getattr(args, "plot", None)
    if plot is not None:  # before the solve: a figure that cannot be written
        check_plot_path(plot)
    return args


def check_plot_path(plot: str) -> None:
    """Refuse a ``--plot`` FILE that is a folder, or whose folders pass through a file."""
    from pathlib import Path

    path = Path(plot)
    if str(plot).strip() == "" or path.is_dir():
        raise OCPDefinitionError(f"`--plot` must name a file, got {str(plot)!r}")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OCPDefinitionError(
                    f"`--plot` {str(plot)!r}: {str(parent)!r} is a file, not a folder")
            break


def check_bench_cases(specs: Sequence[Mapping[str, Any]], solvers: Sequence[str]) -> None:
    """Build every transcription a study names and look up every solver, before it runs.

    Parameters
    ----------
    specs : sequence of mapping
        Transcription specs with ``N`` (`ocpkit.bench.specs.grid`).
    solvers : sequence of str
        Solver names.

    Raises
    ------
    OCPDefinitionError, OptionError, ValueError, TypeError
        The first spec whose transcription cannot be built (an unknown integrator, scheme,
        degree out of range, ...) or the first unknown solver, with the library's message.
    """
    import casadi as ca

    from .bench.specs import make_transcription, method_label
    from .ocp.solvers.registry import solver_preset

    for spec in specs:
        try:
            make_transcription(spec)
        except (ValueError, TypeError) as exc:
            raise type(exc)(f"`--method {method_label(spec)}`: {exc}") from None
    for name in solvers:
        preset = solver_preset(name)
        if not preset.available():
            raise OCPDefinitionError(
                f"`--solver {name}`: this CasADi ({ca.__version__}) has no {preset.plugin} plugin")


_ADDRESS = re.compile(r"^(?:(?P<scheme>tcp|tls|ws|wss)://)?(?P<host>[\w.\-]+|\[[0-9a-fA-F:]+\])"
                      r":(?P<port>\d{1,5})$")


def check_out_folder(out: Path) -> None:
    """Refuse an ``--out`` that names something other than a folder (a file, say)."""
    if out.exists() and not out.is_dir():
        raise OCPDefinitionError(f"`--out` must be a folder, got the file {str(out)!r}")


def check_scheduler(address: str, timeout: float = 5.0) -> None:
    """Refuse a ``--scheduler`` that is no Dask address (``tcp://host:port``) or that
    cannot be reached within `timeout` seconds (instead of Dask's 30 s and a traceback).
    """
    m = _ADDRESS.match(address.strip())
    if m is None or not 0 < int(m.group("port")) < 65536:
        raise OCPDefinitionError(
            f"`--scheduler` must be a Dask scheduler address such as tcp://host:8786, got "
            f"{address!r}")
    if m.group("scheme") not in (None, "tcp"):
        return  # TLS and websockets: left to Dask
    host = m.group("host").strip("[]")
    try:
        with socket.create_connection((host, int(m.group("port"))), timeout=timeout):
            pass
    except OSError as exc:
        raise OCPDefinitionError(
            f"`--scheduler` {address!r} cannot be reached ({exc.strerror or exc}); is the "
            "scheduler running?") from None
