"""Checks of what a `Model` is given: names, bounds, and what its ``ode`` returns.

Each check returns the cleaned value or raises an error from `ocpkit.errors` naming the
argument (`states`, `control_bounds`, `ode`, ...).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from .._validation import check_bounds_pair, check_name
from ..errors import DimensionError, OCPDefinitionError

__all__ = ["check_ode_output"]


def _check_names(names: Sequence[str], what: str) -> tuple[str, ...]:
    if isinstance(names, str):
        raise OCPDefinitionError(f"`{what}` must be a list of names, got the string {names!r}")
    if isinstance(names, (set, frozenset)):
        # a set has no order (it changes with the hash seed), and the order is the layout
        raise OCPDefinitionError(
            f"`{what}` must be an ordered sequence of names (a list or tuple), got a "
            f"{type(names).__name__}: its order would change from run to run"
        )
    try:
        names = tuple(names)
    except TypeError:
        raise OCPDefinitionError(
            f"`{what}` must be a list of names, got {type(names).__name__}") from None
    for n in names:
        if not isinstance(n, str) or not n.isidentifier():
            raise OCPDefinitionError(f"`{what}` entries must be identifiers, got {n!r}")
    if len(set(names)) != len(names):
        raise OCPDefinitionError(f"`{what}` has duplicate names: {list(names)}")
    return names


def _check_disjoint(*groups: tuple[str, ...]) -> None:
    seen: dict[str, str] = {}
    for what, names in zip(("states", "controls", "params", "disturbances"), groups):
        for n in names:
            if n in seen:
                raise OCPDefinitionError(
                    f"the name {n!r} is in both `{seen[n]}` and `{what}`: names must be unique"
                )
            seen[n] = what


def _mx_column(out: Any, nx: int) -> ca.MX:
    """What an ode returned on MX symbols, as an MX column (nx, 1), or an error naming `ode`."""
    if out is None:
        raise OCPDefinitionError(
            f"`ode` returned None: it must return the state derivative, shape ({nx},)")
    if isinstance(out, (list, tuple)):
        out = ca.vertcat(*out)
    if not isinstance(out, (ca.SX, ca.MX, ca.DM)):
        try:
            out = ca.DM(np.asarray(out, dtype=float))
        except (TypeError, ValueError):
            raise OCPDefinitionError(
                f"`ode` must return a casadi expression or a list of them, got "
                f"{type(out).__name__}") from None
    if out.shape == (1, nx) and nx != 1:
        out = out.T
    if out.shape != (nx, 1):
        raise DimensionError(
            f"`ode` must return {nx} derivatives (one per state), got shape {out.shape}")
    return ca.MX(out)


def check_ode_output(out: Any, nx: int, symbols: list) -> ca.SX:
    """What an ``ode`` returned, as an SX column (nx, 1), or an error naming `ode`.

    Rejected: None or non-numeric values, a wrong length, MX expressions, symbols that
    are not the model's (``x``, ``u``, ``p``, ``d`` in `symbols`), relations
    (``u > 0``) and constant NaN or inf entries.
    """
    if out is None:
        raise OCPDefinitionError(
            "`ode` returned None: it must return the state derivative, shape "
            f"({nx},) (did the function forget `return`?)"
        )
    if isinstance(out, (list, tuple)):
        items = list(out)
        for i, item in enumerate(items):
            if not isinstance(item, (ca.SX, ca.DM, int, float, np.floating, np.integer)) or (
                isinstance(item, (ca.SX, ca.DM)) and item.numel() != 1
            ):
                if isinstance(item, ca.MX):
                    raise OCPDefinitionError(
                        "`ode` must be built from the given SX views (x, u, p), "
                        f"got an MX expression in entry {i}"
                    )
                raise OCPDefinitionError(
                    f"`ode` entry {i} must be a scalar expression, got {type(item).__name__} "
                    f"{item!r}"
                )
        out = ca.vertcat(*[ca.SX(float(v)) if not isinstance(v, (ca.SX, ca.DM)) else ca.SX(v)
                           for v in items]) if items else ca.SX(0, 1)
    if isinstance(out, ca.MX):
        raise OCPDefinitionError("`ode` must be built from the given SX views (x, u, p), "
                                 "got an MX expression")
    if not isinstance(out, (ca.SX, ca.DM)):
        try:
            out = ca.DM(np.asarray(out, dtype=float))
        except (TypeError, ValueError, NotImplementedError, RuntimeError):
            raise OCPDefinitionError(
                f"`ode` must return a casadi expression or a list of them, got "
                f"{type(out).__name__} {out!r}"
            ) from None
    out = ca.SX(out)
    if out.shape != (nx, 1):
        if out.shape == (1, nx):
            out = out.T
        else:
            raise DimensionError(
                f"`ode` must return {nx} derivatives (one per state), got shape {out.shape}"
            )
    relations = (ca.OP_LE, ca.OP_LT, ca.OP_EQ, ca.OP_NE, ca.OP_NOT, ca.OP_AND, ca.OP_OR)
    for i in range(nx):
        e = out[i]
        if any(e.is_op(op) for op in relations):
            raise OCPDefinitionError(
                f"`ode` entry {i} is a relation ({e}), not a derivative; use casadi.if_else "
                "for a switch"
            )
        if e.is_constant() and not np.isfinite(float(ca.DM(e))):
            raise OCPDefinitionError(f"`ode` entry {i} is the constant {float(ca.DM(e))}")
    free = [str(v) for v in ca.symvar(out)
            if not any(ca.depends_on(v, s) for s in symbols if s.numel())]
    if free:
        raise OCPDefinitionError(
            f"`ode` uses symbols that are not the model's states, controls, parameters or "
            f"disturbances: {free} (declare a parameter in `params`)"
        )
    return out


def _check_algebraics(
    algebraics: Sequence[str], states: tuple[str, ...], alg: Callable[..., Any] | None
) -> tuple[str, ...]:
    """The names of a DAE's algebraic states, checked against `states` and `alg`."""
    names = _check_names(algebraics, "algebraics")
    clash = set(names) & set(states)
    if clash:
        raise OCPDefinitionError(f"`algebraics` {sorted(clash)} are also states")
    if names and not callable(alg):
        raise OCPDefinitionError("`alg` must be a function giving the algebraic residual "
                                 f"(one per algebraic state), got {alg!r}")
    if alg is not None and not names:
        raise OCPDefinitionError("`alg` needs `algebraics`: the names of the algebraic states")
    return names


def _check_bounds(
    bounds: Mapping[str, tuple[float, float]] | None, names: Sequence[str], what: str
) -> dict[str, tuple[float, float]]:
    """Default bounds by name (`state_bounds`, `control_bounds`), each a checked pair."""
    out: dict[str, tuple[float, float]] = {}
    if bounds is not None and not isinstance(bounds, Mapping):
        raise OCPDefinitionError(
            f"`{what}_bounds` must be a mapping of {what} names to (lower, upper), "
            f"got {type(bounds).__name__}"
        )
    for key, pair in dict(bounds or {}).items():
        check_name(key, names, what)
        if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
            raise OCPDefinitionError(
                f"`{what}_bounds[{key!r}]` must be a pair (lower, upper), got {pair!r}"
            )
        out[key] = check_bounds_pair(pair[0], pair[1], f"{what}_bounds[{key!r}]",
                                     words=("lower", "upper"))
    return out
