"""The benchmark problem library: the built-in problems by name, and lookups among them.

The types, `Problem` and `Reference` (and how a case's objective error is defined), live in
`ocpkit.bench.problem`; they are importable from here too. Users write their own problems
and pass them to `Study` next to the built-in ones (`problems()`); there is no global
registry to mutate.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from types import MappingProxyType

from .problem import Problem, Reference

__all__ = ["Reference", "Problem", "problems", "get_problem", "resolve_problems"]


def problems() -> Mapping[str, Problem]:
    """The built-in problems, by name (a read-only mapping, built fresh each call)."""
    from ._library import builtin_problems

    return MappingProxyType({p.name: p for p in builtin_problems()})


def get_problem(name: str, extra: Iterable[Problem] = ()) -> Problem:
    """The problem called `name`, among the built-ins and `extra`.

    Raises
    ------
    ValueError
        No such problem; the message lists the valid names.
    """
    from .._validation import closest

    table = dict(problems())
    table.update({p.name: p for p in extra})
    if name not in table:
        hint = closest(name, table)
        extra_hint = f" (did you mean {', '.join(map(repr, hint))}?)" if hint else ""
        raise ValueError(f"unknown problem {name!r}{extra_hint}; valid: {', '.join(table)}")
    return table[name]


def resolve_problems(items: Iterable[str | Problem] | None,
                     extra: Iterable[Problem] = ()) -> list[Problem]:
    """Problems from names and `Problem` objects; all built-ins when `items` is None."""
    extra = list(extra)
    if items is None:
        return list(problems().values()) + extra
    out: list[Problem] = []
    for item in items:
        if isinstance(item, Problem):
            out.append(item)
        elif isinstance(item, str):
            out.append(get_problem(item, extra))
        else:
            raise TypeError(f"`problems` entries must be names or Problem objects, got {item!r}")
    names = [p.name for p in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"`problems` names must be unique, got duplicates {dup}")
    return out
