"""Solver presets and option checking: the one place that knows solver names and their options.

A user passes ``solver="ipopt" | "fatrop" | "sqpmethod"`` and a flat ``solver_options``
dict. Keys may be CasADi ``nlpsol`` options (``"print_time"``), plugin options in dotted
form (``"ipopt.tol"``), nested (``{"ipopt": {"tol": 1e-6}}``) or bare when the name is
unambiguous (``"tol"`` for IPOPT). Every name is checked before anything is built: CasADi
silently ignores some misspelt names; ocpkit raises `OptionError` listing the closest ones.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca

from ..._validation import check_options, closest
from ...errors import OptionError
from .option_names import IPOPT_OPTIONS, NLPSOL_OPTIONS
from .option_values import check_option_values

__all__ = ["SolverPreset", "SOLVERS", "solver_preset", "resolve_options"]

_QPSOLS = ("qpoases", "osqp", "qrqp")
_GENERAL_CONIC = frozenset(
    {"error_on_fail", "print_time", "record_time", "verbose", "discrete", "print_problem",
     "print_info", "print_out", "print_in", "equality"}
)


@dataclass(frozen=True)
class SolverPreset:
    """How ocpkit calls one CasADi NLP solver.

    Attributes
    ----------
    name : str
        The name users pass (``solver=...``).
    plugin : str
        The CasADi ``nlpsol`` plugin.
    defaults : mapping
        Options applied unless the user overrides them.
    plugin_options : frozenset or None
        Valid names inside the plugin's own option dict (None: not known, checked by CasADi).
    stagewise : bool
        Whether the solver needs the NLP laid out stage by stage, with a free final time
        carried as a state (fatrop).
    equality_flags : bool
        Whether the solver needs the ``equality`` flag of each constraint row.
    description : str
    """

    name: str
    plugin: str
    defaults: Mapping[str, Any]
    plugin_options: frozenset | None
    stagewise: bool = False
    equality_flags: bool = False
    description: str = ""
    aliases: tuple[str, ...] = field(default=())


# MUMPS inside IPOPT, set for the sparse, banded KKT systems of transcribed OCPs: QAMD
# ordering (approximate minimum degree that sets aside quasi-dense rows, such as a free
# final time that enters every interval; IPOPT's automatic choice, METIS for large systems,
# is recomputed every solve and orders these matrices no better) and no matrix scaling (the
# maximum-transversal scaling is an analysis step repeated every solve). P1 multiple
# shooting at N = 3200: 0.94 -> 0.45 s a solve with the same iterations; collocation at
# N = 1600: 1.17 -> 0.94 s; N = 50: about 5 % less (benchmarks/scaling.py,
# benchmarks/unicycle.py). The whole bench study solves with the same iteration counts.
# Any of them can be overridden.
MUMPS_DEFAULTS = {"mumps_pivot_order": 6, "mumps_scaling": 0, "mumps_permuting_scaling": 0}

SOLVERS: Mapping[str, SolverPreset] = {
    "ipopt": SolverPreset(
        name="ipopt",
        plugin="ipopt",
        defaults={
            "print_time": False,
            "error_on_fail": False,
            "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-8, "max_iter": 3000,
                      **MUMPS_DEFAULTS},
        },
        plugin_options=IPOPT_OPTIONS,
        description="IPOPT interior point (MUMPS), exact Hessian; the default",
    ),
    "fatrop": SolverPreset(
        name="fatrop",
        plugin="fatrop",
        defaults={
            "print_time": False,
            "error_on_fail": False,
            "structure_detection": "auto",
            # No soft restoration: its trial step skips the evaluation check, so a point
            # with NaN dynamics can be accepted and fatrop then spins forever (sanitize.py).
            "fatrop": {"print_level": 0, "tol": 1e-8, "max_iter": 3000,
                       "soft_rest_pd_error_reduction_factor": 0.0},
        },
        plugin_options=None,
        stagewise=True,
        equality_flags=True,
        description="fatrop: structure-exploiting interior point for stage-wise OCPs",
    ),
    "sqpmethod": SolverPreset(
        name="sqpmethod",
        plugin="sqpmethod",
        defaults={
            "print_time": False,
            "error_on_fail": False,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "qpsol": "qpoases",
            "convexify_strategy": "regularize",
            "max_iter": 500,
            "tol_pr": 1e-8,
            "tol_du": 1e-8,
        },
        plugin_options=None,
        description="CasADi SQP with qpOASES (default) or OSQP as QP solver; a warm-start solver",
    ),
}

_QPSOL_DEFAULTS: dict[str, dict[str, Any]] = {
    "qpoases": {"printLevel": "none", "error_on_fail": False},
    # qrqp: CasADi's own active-set QP solver, the one `generate_c` can turn into C.
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False,
             "error_on_fail": False},
    "osqp": {"error_on_fail": False, "osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9,
                                                "max_iter": 10000, "polish": True}},
}


def solver_preset(solver: str) -> SolverPreset:
    """Return the preset for `solver`, or raise `OptionError` listing the valid names."""
    if not isinstance(solver, str) or solver not in SOLVERS:
        hint = closest(str(solver), SOLVERS)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise OptionError(
            f"unknown `solver` {solver!r}{extra} (valid: {', '.join(SOLVERS)})"
        )
    return SOLVERS[solver]


def _merge(base: dict, extra: Mapping) -> dict:
    out = copy.deepcopy(base)
    for k, v in extra.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v) if isinstance(v, Mapping) else v
    return out


def resolve_options(
    preset: SolverPreset, solver_options: Mapping[str, Any] | None,
    suggested: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Merge the preset's defaults with the user's options, checking every name.

    Parameters
    ----------
    preset : SolverPreset
        The solver's preset.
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
    top_valid = NLPSOL_OPTIONS[preset.plugin]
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
            user = _merge(user, {plugin: {name: value}})
        elif key in top_valid:
            user = _merge(user, {key: value})
        elif preset.plugin_options is not None and key in preset.plugin_options:
            user = _merge(user, {plugin: {key: value}})
        else:
            pool = set(top_valid) | set(preset.plugin_options or ())
            hint = closest(key, pool)
            extra = f"; did you mean {', '.join(map(repr, hint))}?" if hint else ""
            raise OptionError(f"unknown {preset.name} option {key!r}{extra}")
    if plugin in user and not isinstance(user[plugin], Mapping):
        raise OptionError(f"option {plugin!r} must be a dict of {plugin} options")
    if preset.plugin_options is not None and plugin in user:
        check_options(user[plugin], preset.plugin_options, f"{plugin} option")
    opts = _merge(dict(preset.defaults), user)
    check_option_values(plugin, opts, user, preset.name)
    if plugin == "sqpmethod":
        qpsol = opts.get("qpsol")
        if qpsol not in _QPSOLS or not ca.has_conic(qpsol):
            raise OptionError(
                f"`qpsol` must be one of {', '.join(_QPSOLS)} for sqpmethod, got {qpsol!r}"
            )
        qp_user = opts.get("qpsol_options", {})
        valid = set(ca.conic_options(qpsol)) | _GENERAL_CONIC
        check_options(qp_user, valid, f"{qpsol} option")
        opts["qpsol_options"] = _merge(_QPSOL_DEFAULTS[qpsol], qp_user)
    return opts


def is_option_error(message: str) -> bool:
    """Whether a CasADi error message says an option name or value was not accepted."""
    keys = ("option not supported", "No such", "Unknown option", "not a valid option")
    return any(k in message for k in keys)
