"""The registered solvers and option checking: the one place that lists solvers by name.

A user passes ``solver="ipopt" | "fatrop" | "sqpmethod" | "sqp_hpipm"`` (a name in `SOLVERS`) or a
`Solver` object of their own, and a flat ``solver_options`` dict. Keys may be CasADi
``nlpsol`` options (``"print_time"``), plugin options in dotted form (``"ipopt.tol"``),
nested (``{"ipopt": {"tol": 1e-6}}``) or bare when the name is unambiguous (``"tol"`` for
IPOPT). Every name is checked before anything is built: CasADi silently ignores some
misspelt names; ocpkit raises `OptionError` listing the closest ones.

Adding a solver is one module defining its `Solver` and one line in `SOLVERS` below.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from ..._validation import check_options, closest
from ...errors import OptionError
from .base import Solver, merge_options, thawed
from .fatrop import FATROP
from .ipopt import IPOPT
from .option_values import check_option_values
from .sqp_hpipm import SQP_HPIPM
from .sqpmethod import SQPMETHOD

__all__ = ["Solver", "SolverPreset", "SOLVERS", "solver_preset", "resolve_options",
           "budget_options", "registered", "solver_choices", "CODEGEN_SOLVER", "is_option_error"]

#: The registered solvers by name, read-only. One line per solver.
SOLVERS: Mapping[str, Solver] = MappingProxyType({
    "ipopt": IPOPT,
    "fatrop": FATROP,
    "sqpmethod": SQPMETHOD,
    "sqp_hpipm": SQP_HPIPM,
})

#: Former name of `Solver`.
SolverPreset = Solver

#: The default solver of the exported plan functions (`OCP.to_function`): the first
#: registered one CasADi generates C code for.
CODEGEN_SOLVER: str = next(n for n, s in SOLVERS.items() if s.codegen_options is not None)


def solver_preset(solver: str | Solver) -> Solver:
    """The `Solver` of `solver`: a registered name or a `Solver` object (returned as is).

    Raises
    ------
    OptionError
        For anything else, listing the valid names (and the closest one).
    """
    if isinstance(solver, Solver):
        return solver
    if not isinstance(solver, str) or solver not in SOLVERS:
        hint = closest(str(solver), SOLVERS)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise OptionError(
            f"unknown `solver` {solver!r}{extra} (valid: {', '.join(SOLVERS)}, or a Solver)"
        )
    return SOLVERS[solver]


def registered(flag: str) -> tuple[str, ...]:
    """The names of the registered solvers whose attribute `flag` is set (true, not None)."""
    return tuple(n for n, s in SOLVERS.items()
                 if getattr(s, flag) is not None and getattr(s, flag) is not False)


def solver_choices(flag: str) -> str:
    """``"solver='ipopt'"`` (or several joined by "or"): the registered solvers with `flag`
    set, for messages.
    """
    return " or ".join(f"solver={n!r}" for n in registered(flag)) or "another solver"


def budget_options(solver: Solver, max_iter: int | None,
                   max_time: float | None) -> dict[str, Any]:
    """The options that bound a solve of `solver` to `max_iter` iterations and `max_time` s.

    Raises
    ------
    OptionError
        For a budget `solver` has no option for, naming the registered solvers that have one.
    """
    out: dict[str, Any] = {}
    if max_iter is not None:
        if solver.iteration_option is None:
            raise OptionError(f"`max_iter` needs {solver_choices('iteration_option')}; "
                              f"{solver.name} has no iteration limit")
        out = merge_options(out, solver.option(solver.iteration_option, max_iter))
    if max_time is not None:
        if solver.time_option is None:
            raise OptionError(f"`max_time` needs {solver_choices('time_option')} (a wall-time "
                              f"limit); {solver.name} has no time limit: use `max_iter`")
        out = merge_options(out, solver.option(solver.time_option, max_time))
    return out


def resolve_options(
    preset: Solver, solver_options: Mapping[str, Any] | None,
    suggested: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Merge the solver's defaults with the user's options, checking every name.

    Parameters
    ----------
    preset : Solver
        The solver whose defaults and option names apply.
    solver_options : mapping or None
        The user's options (see the module docstring for the accepted forms).
    suggested : mapping, optional
        A transcription's suggestions (`Transcription.solver_defaults`); the user's
        options override them.

    Returns
    -------
    dict
        Options ready for ``casadi.nlpsol``.

    Raises
    ------
    OptionError
        For an unknown option name, listing the closest valid ones.
    """
    if solver_options is None:
        solver_options = {}
    if not isinstance(solver_options, Mapping):
        raise OptionError(
            f"`solver_options` must be a dict, got {type(solver_options).__name__}"
        )
    if suggested:
        solver_options = {**suggested, **solver_options}
    top_valid = preset.top_options
    plugin = preset.plugin
    user: dict[str, Any] = {}
    for key, value in solver_options.items():
        if not isinstance(key, str):
            raise OptionError(f"`solver_options` keys must be strings, got {key!r}")
        if "." in key:
            head, _, name = key.partition(".")
            if head != plugin:
                raise OptionError(
                    f"option {key!r} is for {head!r}, but the solver is {preset.name!r}"
                )
            user = merge_options(user, {plugin: {name: value}})
        elif key in top_valid:
            user = merge_options(user, {key: value})
        elif preset.plugin_options is not None and key in preset.plugin_options:
            user = merge_options(user, {plugin: {key: value}})
        else:
            pool = set(top_valid) | set(preset.plugin_options or ())
            hint = closest(key, pool)
            extra = f"; did you mean {', '.join(map(repr, hint))}?" if hint else ""
            raise OptionError(f"unknown {preset.name} option {key!r}{extra}")
    if plugin in user and not isinstance(user[plugin], Mapping):
        raise OptionError(f"option {plugin!r} must be a dict of {plugin} options")
    if preset.plugin_options is not None and plugin in user:
        check_options(user[plugin], preset.plugin_options, f"{plugin} option")
    opts = merge_options(thawed(preset.defaults), user)
    check_option_values(preset, opts, user)
    return preset.finish_options(opts)


def is_option_error(message: str) -> bool:
    """Whether a CasADi error message says an option name or value was not accepted."""
    keys = ("option not supported", "No such", "Unknown option", "not a valid option")
    return any(k in message for k in keys)
