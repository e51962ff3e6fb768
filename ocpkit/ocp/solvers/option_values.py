"""Solver option values checked before anything is built: type, range and enumeration.

`ocpkit.ocp.solvers.registry` checks option *names*; this module checks their *values*, so that a
wrong one raises `OptionError` naming the option and what it takes, instead of a raw
``RuntimeError`` from deep in the build (with IPOPT's reason printed to stdout only).

- CasADi's own options (``print_time``, ``max_iter`` of sqpmethod, ...): the type CasADi
  declares (``casadi.nlpsol_option_type``), the enumeration its description lists
  (``"limited-memory|exact"``), and for iteration limits and tolerances the obvious range
  (an integer >= 0, a number > 0).
- IPOPT's options: IPOPT itself, on a one-variable problem built with the user's IPOPT
  options and its output captured: IPOPT's documented range or list of settings is the
  message.
- Options of a plugin CasADi does not list (fatrop's): the same rules for limits and
  tolerances.
- Every number, at any depth: finite (a NaN option makes fatrop spin and IPOPT run on
  garbage), and an integer within the 32-bit range the solvers store it in (``2**40``
  iterations used to wrap around modulo ``2**32``).
- IPOPT's ``linear_solver``: one this IPOPT can load (a one-variable solve with it), so an
  HSL solver that is not installed is refused before the build.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import sys
import tempfile
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ...errors import OptionError

if TYPE_CHECKING:
    from .base import Solver

__all__ = ["check_option_values", "ipopt_reason"]

_INTEGER = (int, np.integer)
_REAL = (int, float, np.integer, np.floating)


def _is_bool(v: Any) -> bool:
    return isinstance(v, (bool, np.bool_)) or (isinstance(v, _INTEGER) and v in (0, 1))


#: Settings CasADi lists under another spelling than the one it reads: (plugin, option) to
#: {listed: read}. sqpmethod documents ``NONE`` (no convexification) and accepts ``none``.
_READ_AS = {("sqpmethod", "convexify_strategy"): {"NONE": "none"}}


def _enumeration(plugin: str, name: str) -> list[str] | None:
    """The settings CasADi's description of option `name` lists (``"a|b|c. ..."``), in the
    spelling CasADi reads (`_READ_AS`).
    """
    try:
        info = ca.nlpsol_option_info(plugin, name)
    except RuntimeError:
        return None
    head = info.split(". ")[0].strip()
    if "|" not in head or not re.fullmatch(r"[\w\-]+(\s*\|\s*[\w\-]+)+", head):
        return None
    read_as = _READ_AS.get((plugin, name), {})
    return [read_as.get(v.strip(), v.strip()) for v in head.split("|")]


def _range_rule(name: str, value: Any, where: str) -> None:
    """Iteration limits are integers >= 0, tolerances numbers > 0, print levels integers >= 0."""
    if name in ("max_iter", "print_level", "max_soc", "min_iter") or name.endswith("_iter"):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, _INTEGER) or value < 0:
            raise OptionError(f"{where} option `{name}` must be an integer >= 0, got {value!r}")
    elif name == "tol" or name.startswith("tol_") or name.endswith("_tol"):
        if (isinstance(value, (bool, np.bool_)) or not isinstance(value, _REAL)
                or not math.isfinite(float(value)) or value <= 0):
            raise OptionError(f"{where} option `{name}` must be a finite number > 0, got {value!r}")


_INT_MIN, _INT_MAX = -(2 ** 31), 2 ** 31 - 1


def _check_number(name: str, value: Any, where: str) -> None:
    """Any number, nested or not: finite, and an integer within the solvers' 32-bit range."""
    if isinstance(value, Mapping):
        for key, inner in value.items():
            _check_number(f"{name}.{key}", inner, where)
    elif isinstance(value, (bool, np.bool_)):
        return
    elif isinstance(value, _INTEGER):
        if not _INT_MIN <= int(value) <= _INT_MAX:
            raise OptionError(
                f"{where} option `{name}` must be an integer within [-2**31, 2**31 - 1] "
                f"(the solvers store it in 32 bits), got {value!r}"
            )
    elif isinstance(value, _REAL) and not math.isfinite(float(value)):
        raise OptionError(
            f"{where} option `{name}` must be a finite number, got {value!r} "
            "(for 'no limit' give a large finite value, such as 1e19)"
        )


def _check_linear_solver(inner: Mapping[str, Any], where: str) -> None:
    """IPOPT's `linear_solver`: one this IPOPT can load, tried on a one-variable solve."""
    name = inner.get("linear_solver")
    if not isinstance(name, str) or name == "mumps":
        return
    x = ca.SX.sym("x")
    solver = ca.nlpsol("ocpkit_linear_solver_check", "ipopt", {"x": x, "f": (x - 1) ** 2},
                       {"ipopt": {"print_level": 0, "sb": "yes", "linear_solver": name},
                        "print_time": False, "error_on_fail": False})
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        solver(x0=0)
    if solver.stats().get("return_status") == "Invalid_Option":
        raise OptionError(
            f"{where} option `linear_solver` {name!r} is not available in this IPOPT build "
            "(its library cannot be loaded); use 'mumps' (always there) or install it"
        )


def _check_casadi(plugin: str, name: str, value: Any, where: str) -> None:
    try:
        kind = ca.nlpsol_option_type(plugin, name)
    except RuntimeError:
        return
    bad = None
    if kind == "OT_BOOL" and not _is_bool(value):
        bad = "True or False"
    elif kind == "OT_INT" and (isinstance(value, (bool, np.bool_))
                               or not isinstance(value, _INTEGER)):
        bad = "an integer"
    elif kind == "OT_DOUBLE" and (isinstance(value, (bool, np.bool_))
                                  or not isinstance(value, _REAL) or math.isnan(float(value))):
        bad = "a number"
    elif kind == "OT_STRING" and not isinstance(value, str):
        bad = "a string"
    elif kind == "OT_DICT" and not isinstance(value, Mapping):
        bad = "a dict"
    elif kind == "OT_FUNCTION" and not isinstance(value, ca.Function):
        # a Python function here ended in SWIG's overload message at the build
        bad = "a casadi.Function (such as an instance of a casadi.Callback subclass)"
    if bad:
        raise OptionError(f"{where} option `{name}` must be {bad}, got {value!r}")
    if kind == "OT_STRING":
        allowed = _enumeration(plugin, name)
        if allowed is not None and value not in allowed:
            raise OptionError(
                f"{where} option `{name}` must be one of {', '.join(map(repr, allowed))}, "
                f"got {value!r}"
            )
    if kind in ("OT_INT", "OT_DOUBLE"):
        _range_rule(name, value, where)


def _ipopt_try(options: Mapping[str, Any]) -> tuple[str | None, str]:
    """Build a one-variable IPOPT with `options`: (CasADi's error or None, IPOPT's output)."""
    x = ca.SX.sym("x")
    opts = {"ipopt": {"print_level": 0, "sb": "yes", **options}, "print_time": False}
    error = None
    buffer = io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as out:
        saved = os.dup(1)
        try:  # IPOPT writes through CasADi to sys.stdout, or to file descriptor 1
            sys.stdout.flush()
            os.dup2(out.fileno(), 1)
            with contextlib.redirect_stdout(buffer):
                try:
                    ca.nlpsol("ocpkit_option_check", "ipopt", {"x": x, "f": x ** 2}, opts)
                except RuntimeError as exc:
                    error = str(exc)
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        out.seek(0)
        text = out.read().decode(errors="replace")
    return error, buffer.getvalue() + text


def ipopt_reason(options: Mapping[str, Any]) -> str | None:
    """Why IPOPT rejects `options` (its own words, naming the option), or None."""
    for name, value in options.items():
        if not isinstance(value, (str, bool, np.bool_) + _REAL):
            return f"option `{name}` must be a number or a string, got {value!r}"
    error, text = _ipopt_try(options)
    if error is None:
        return None
    m = re.search(r'Setting: "(.*?)" is not a valid setting for Option: (\w+)\.', text)
    if m:
        doc = text[m.end():].strip().splitlines()
        keep = [ln.strip() for ln in doc if ln.strip() and not ln.startswith("###")
                and not ln.startswith("Category")][:12]
        return f"option `{m.group(2)}`: IPOPT rejects {m.group(1)!r}: " + " ".join(keep)
    for name, value in options.items():  # which one? (a type CasADi cannot pass on)
        if len(options) > 1 and _ipopt_try({name: value})[0] is None:
            continue
        kind = "a string" if not isinstance(value, str) else "a number"
        return (f"option `{name}`: IPOPT rejects {value!r} "
                f"({error.strip().splitlines()[-1].strip()}; it expects {kind}?)")
    return error.strip().splitlines()[-1]


def check_option_values(solver: "Solver", opts: Mapping[str, Any],
                        user: Mapping[str, Any]) -> None:
    """Raise `OptionError` for a value of the user's options that the solver cannot take.

    Parameters
    ----------
    solver : Solver
        The solver (its plugin, its name for messages and its own value check,
        `Solver.check_values`).
    opts : mapping
        The merged options (defaults and the user's), as given to ``casadi.nlpsol``.
    user : mapping
        The user's options alone, in the same nested form (only these are checked, so a
        default is never blamed).
    """
    plugin = solver.plugin
    for name, value in user.items():
        if name == plugin and isinstance(value, Mapping):  # named as the user wrote them
            for inner_name, inner_value in value.items():
                _check_number(inner_name, inner_value, solver.name)
            continue
        _check_number(name, value, solver.name)
        _check_casadi(plugin, name, value, solver.name)
    inner = user.get(plugin)
    if not inner:
        return
    for name, value in inner.items():
        _range_rule(name, value, solver.name)
    if solver.check_values is not None:
        reason = solver.check_values(inner)
        if reason is not None:
            raise OptionError(f"{solver.name} {reason}")
    if plugin == "ipopt":
        _check_linear_solver(inner, solver.name)
