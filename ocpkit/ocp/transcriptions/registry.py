"""The transcriptions by name: what ``ocpkit solve --method`` and the benchmarks call them.

Each entry is a `Method`: the class, the defaults of its options (those the benchmarks
fill in, so that equal choices have equal specs), and the grammar of its short label
(``ms-rk4x4``, ``dc-radau3``): a regular expression of what follows the name, whose named
groups are options, and the function that writes it. A new transcription is one line of
`TRANSCRIPTIONS` (its name, its class; the label grammar is optional: without one the
label is the name, options appended as ``+key=value``). `transcriptions` gives the table
with further methods for one call, without changing this one.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from .base import Transcription
from .collocation import DirectCollocation
from .shooting import MultipleShooting, SingleShooting

__all__ = ["Method", "TRANSCRIPTIONS", "transcriptions", "method_of", "parse_label",
           "format_label"]


def _no_label(spec: Mapping[str, Any]) -> tuple[str, frozenset[str]]:
    return "", frozenset()


@dataclass(frozen=True)
class Method:
    """A transcription as a named choice.

    Parameters
    ----------
    cls : type
        A `Transcription` subclass, called as ``cls(N=..., **options)``.
    defaults : mapping, optional
        Its options' defaults in a spec (JSON values); their keys are the options the
        ``ocpkit solve`` command passes on to it.
    pattern : str, optional
        Regular expression of the label after the name; named groups are options (all
        digits: an int).
    label : callable, optional
        ``label(spec) -> (text after the name, options it wrote)``.
    grammar : str, optional
        The label's grammar after the name, for help texts (``[-SCHEME][DEGREE]``).
    description : str, optional
        One line for help texts.
    """

    cls: type[Transcription]
    defaults: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    pattern: str = ""
    label: Callable[[Mapping[str, Any]], tuple[str, frozenset[str]]] = _no_label
    grammar: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not (isinstance(self.cls, type) and issubclass(self.cls, Transcription)):
            raise TypeError(f"`cls` must be a Transcription subclass, got {self.cls!r}")
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))


def _shooting_label(spec: Mapping[str, Any]) -> tuple[str, frozenset[str]]:
    text = f"-{spec['integrator']}" + (f"x{spec['substeps']}" if spec["substeps"] != 1 else "")
    return text, frozenset({"integrator", "substeps"})


def _collocation_label(spec: Mapping[str, Any]) -> tuple[str, frozenset[str]]:
    return f"-{spec['scheme']}{spec['degree']}", frozenset({"scheme", "degree"})


def _shooting(cls: type[Transcription], description: str) -> Method:
    return Method(cls, defaults={"integrator": "rk4", "substeps": 1},
                  pattern=r"(?:-(?P<integrator>[a-z0-9_]+?))?(?:x(?P<substeps>\d+))?",
                  label=_shooting_label, grammar="[-INTEGRATOR][xSUBSTEPS]",
                  description=description)


#: The built-in transcriptions by name (read-only).
TRANSCRIPTIONS: Mapping[str, Method] = MappingProxyType({
    "ms": _shooting(MultipleShooting, "multiple shooting"),
    "ss": _shooting(SingleShooting, "single shooting"),
    "dc": Method(DirectCollocation, defaults={"scheme": "radau", "degree": 3},
                 pattern=r"(?:-(?P<scheme>[a-z_]+?))?(?P<degree>\d+)?",
                 label=_collocation_label, grammar="[-SCHEME][DEGREE]",
                 description="direct collocation"),
})


def transcriptions(extra: Mapping[str, Method] | None = None) -> Mapping[str, Method]:
    """The built-in transcriptions and `extra` (a new read-only mapping; `extra` wins)."""
    if not extra:
        return TRANSCRIPTIONS
    for name, method in extra.items():
        if not isinstance(name, str) or not re.fullmatch(r"[a-z][a-z0-9_]*", name):
            raise ValueError(f"a transcription name must be lower-case letters, digits and _, "
                             f"got {name!r}")
        if not isinstance(method, Method):
            raise TypeError(f"transcription {name!r} must be a Method, got {method!r}")
    return MappingProxyType({**TRANSCRIPTIONS, **extra})


def method_of(name: str, table: Mapping[str, Method] | None = None) -> Method:
    """The `Method` called `name` in `table` (default: the built-ins); ValueError if none."""
    table = TRANSCRIPTIONS if table is None else table
    if not isinstance(name, str) or name not in table:
        raise ValueError(f"`method` must be one of {', '.join(table)}, got {name!r}")
    return table[name]


def parse_label(label: str, table: Mapping[str, Method] | None = None) -> dict[str, Any] | None:
    """The spec (``method`` and the options the label names) of a label, or None."""
    table = TRANSCRIPTIONS if table is None else table
    text = label.strip().lower()
    for name, method in table.items():
        match = re.fullmatch(re.escape(name) + method.pattern, text)
        if match is not None:
            out: dict[str, Any] = {"method": name}
            for key, value in match.groupdict().items():
                if value:
                    out[key] = int(value) if value.isdigit() else value
            return out
    return None


def format_label(spec: Mapping[str, Any], table: Mapping[str, Method] | None = None) -> str:
    """The label of a full spec (every default filled in): ``ms-rk4``, ``dc-radau3``;
    options outside the method's grammar are appended as ``+key=value``.
    """
    method = method_of(spec["method"], table)
    text, used = method.label(spec)
    rest = sorted(k for k in spec if k not in used | {"method", "N"})
    return spec["method"] + text + "".join(f"+{k}={json.dumps(spec[k])}" for k in rest)
